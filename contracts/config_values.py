"""Checked reading of user configuration values (YAML files, mappings, numbers, vectors).

One place for the rules every loader follows (scenario, airframe, mission, parameters): an
unknown key, a wrong type, a non-finite or out-of-range number, or a YAML syntax error raises
``ConfigError`` with one line naming the file, the key and the reason.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from contracts.config_error import ConfigError
from contracts.suggest import did_you_mean


def check_keys(where: str, d: Any, allowed: set[str]) -> dict:
    """``d`` must be a mapping whose keys are all in ``allowed``."""
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(d).__name__}")
    unknown = sorted(set(d) - allowed)
    if unknown:
        hint = did_you_mean(str(unknown[0]), sorted(allowed))
        raise ConfigError(f"{where}: unknown key '{unknown[0]}'{hint} (allowed: {', '.join(sorted(allowed))})")
    return d


def number(where: str, v: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite number (bools refused), optionally > 0 or >= 0."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    v = float(v)
    if positive and v <= 0.0:
        raise ConfigError(f"{where}: must be > 0, got {v}")
    if nonneg and v < 0.0:
        raise ConfigError(f"{where}: must be >= 0, got {v}")
    return v


def vec3(where: str, v: Any, **kw: bool) -> tuple[float, float, float]:
    """A list of three numbers (each checked like ``number``)."""
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ConfigError(f"{where}: expected a list of 3 numbers, got {v!r}")
    return tuple(number(f"{where}[{k}]", x, **kw) for k, x in enumerate(v))  # type: ignore[return-value]


#: libyaml's safe loader (6-8x faster than the pure-Python one, same documents; PyYAML's wheels
#: ship it): every autopilot parses the parameter table and its scenario at start-up
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_yaml(path: Path) -> Any:
    """Parse a YAML file; errors name the file (and the line of a syntax error)."""
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None
    try:
        return yaml.load(text, Loader=_SAFE_LOADER)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"{path}: invalid YAML{at}: {getattr(err, 'problem', err)}") from None


def load_yaml_mapping(path: Path) -> dict:
    """A YAML file that must hold a mapping at the top level."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data
