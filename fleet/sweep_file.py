"""Sweep files: a scenario and the axes of a full-factorial study over it (``hexa-fleet sweep``).

Schema (every key checked; paths relative to the sweep file)::

    name: envelope-vs-wind
    scenario: ../scenarios/fleet_flight.yaml # the scenario every point starts from
    set:                                  # optional: scenario keys every point takes, by dotted
      sensors.feed: state                 # path or as whole sections, before its axes
      noise: {position_std_m: 0.002}
    duration_s: 30                        # optional: mission seconds of every point
    axes:                                 # full factorial product, in this order
      seed: [1, 2, 3]                     # the scenario's seed
      strategy: [fixed, switching, relative]
      envelope_scale: [0.75, 1.0, 1.5]    # margins scaled about the reference (fleet/envelope_scale.py)
      params.TRIG_LAMBDA: [0.3, 0.5]      # controller parameter overrides, the names of --set
      wind.mean_w_mps: [[0, 0, 0], [3, 0, 0]]   # any scenario key by its dotted path

Every point's scenario is built and checked when the sweep is loaded, so a bad value is one
``ConfigError`` naming the sweep file, the axis and the value before anything runs.
"""
from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autopilot.params.vehicle_params import load_params
from autopilot.params.vehicle_params import table as param_table
from autopilot.control.trigger import STRATEGIES
from contracts.config_error import ConfigError
from contracts.config_values import check_keys, load_yaml_mapping
from contracts.suggest import did_you_mean
from contracts.scenario import parse_scenario

SPECIAL_AXES = ("seed", "strategy", "envelope_scale")


@dataclass(frozen=True)
class SweepPoint:
    """One point: its axis values (in axis order) and everything a worker needs to fly it."""

    index: int
    values: tuple[tuple[str, Any], ...]
    scenario_path: str
    scenario_data: dict
    strategy: str
    overrides: dict[str, float]
    envelope_scale: float
    duration_s: float | None


@dataclass(frozen=True)
class Sweep:
    path: str
    name: str
    scenario_path: str
    duration_s: float | None
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    points: tuple[SweepPoint, ...]


def _set_dotted(data: dict, dotted: str, value: Any, where: str) -> None:
    *parents, leaf = dotted.split(".")
    node = data
    for key in parents:
        nxt = node.setdefault(key, {})
        if not isinstance(nxt, dict):
            raise ConfigError(f"{where}: scenario key '{key}' is not a section")
        node = nxt
    node[leaf] = copy.deepcopy(value)


def _check_axis(f: str, name: str, values: Any) -> tuple[Any, ...]:
    where = f"{f}: axes.{name}"
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}: expected a non-empty list of values")
    if name == "seed":
        if any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in values):
            raise ConfigError(f"{where}: expected non-negative integers, got {values!r}")
    elif name == "strategy":
        bad = [v for v in values if v not in STRATEGIES]
        if bad:
            raise ConfigError(f"{where}: {bad[0]!r} is not one of {', '.join(STRATEGIES)}"
                              f"{did_you_mean(str(bad[0]), STRATEGIES)}")
    elif name == "envelope_scale":
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0)
               for v in values):
            raise ConfigError(f"{where}: expected positive numbers, got {values!r}")
    elif name.startswith("params."):
        param = name[len("params."):]
        if param not in param_table():
            raise ConfigError(f"{where}: no controller parameter named {param!r}{did_you_mean(param, param_table())}")
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
            raise ConfigError(f"{where}: expected numbers, got {values!r}")
    if len({repr(v) for v in values}) != len(values):
        raise ConfigError(f"{where}: a value appears twice")
    return tuple(values)


#: the axes that are not scenario keys
SPECIAL_AXES = ("seed", "strategy", "envelope_scale")


def _dotted_keys(d: Any, prefix: str = "") -> list[str]:
    """Every key path of a mapping (``noise.enabled``), sections included."""
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(f"{prefix}{k}")
            out += _dotted_keys(v, f"{prefix}{k}.")
    return out


def _check_scenario_axis(f: str, name: str, value: Any, base: dict, scenario_path: str) -> None:
    """An axis that names a scenario key must name one the scenario knows: else one line with
    the nearest axes and keys (an error of every point alike is an error of the axis)."""
    if name in SPECIAL_AXES or name.startswith("params."):
        return
    scen = copy.deepcopy(base)
    _set_dotted(scen, name, value, f"{f}: axes.{name}")
    try:
        parse_scenario(scen, scenario_path)
    except ConfigError as err:
        if "unknown key" in str(err):
            near = did_you_mean(name, [*SPECIAL_AXES, *_dotted_keys(base)])
            raise ConfigError(f"{f}: axes.{name}: no such axis: not {', '.join(SPECIAL_AXES)} or params.NAME, "
                              f"and not a key of {Path(scenario_path).name}{near}") from None


def parse_sweep(data: dict, path: str) -> Sweep:
    f = path
    check_keys(f, data, {"name", "scenario", "set", "duration_s", "axes"})
    if not isinstance(data.get("scenario"), str):
        raise ConfigError(f"{f}: scenario: expected the path of a scenario file")
    scenario_path = str((Path(path).parent / data["scenario"]).resolve())
    base = load_yaml_mapping(Path(scenario_path))
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise ConfigError(f"{f}: set: expected a mapping of scenario keys to the values every point takes")
    for name, v in fixed.items():
        _set_dotted(base, str(name), v, f"{f}: set.{name}")
    try:
        parse_scenario(copy.deepcopy(base), scenario_path)
    except ConfigError as err:
        if fixed:
            raise ConfigError(f"{f}: set: {err}") from None
    duration = data.get("duration_s")
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float))
                                 or not (math.isfinite(duration) and duration > 0)):
        raise ConfigError(f"{f}: duration_s: expected a positive number of seconds, got {duration!r}")
    axes_in = data.get("axes")
    if not isinstance(axes_in, dict) or not axes_in:
        raise ConfigError(f"{f}: axes: expected a mapping of axis name to a list of values")
    axes = tuple((str(k), _check_axis(f, str(k), v)) for k, v in axes_in.items())
    for name, values in axes:
        _check_scenario_axis(f, name, values[0], base, scenario_path)
    points = []
    for k, combo in enumerate(itertools.product(*(vals for _, vals in axes))):
        values = tuple((name, v) for (name, _), v in zip(axes, combo))
        scen = copy.deepcopy(base)
        strategy, scale, overrides = None, 1.0, {}
        for name, v in values:
            if name == "seed":
                scen["seed"] = v
            elif name == "strategy":
                strategy = v
            elif name == "envelope_scale":
                scale = float(v)
            elif name.startswith("params."):
                overrides[name[len("params."):]] = float(v)
            else:
                _set_dotted(scen, name, v, f"{f}: axes.{name}")
        try:
            sc = parse_scenario(scen, scenario_path)
            strategy = strategy or sc.controller.strategy  # no strategy axis: the scenario's
            for i in range(sc.fleet.n_vehicles):  # parameter bounds, as the runner will check them
                load_params(sc.controller.preset, i, {**dict(sc.controller.overrides), **overrides})
        except ConfigError as err:
            raise ConfigError(f"{f}: point {dict(values)}: {err}") from None
        points.append(SweepPoint(k, values, scenario_path, scen, strategy, overrides, scale,
                                 None if duration is None else float(duration)))
    return Sweep(path, str(data.get("name", Path(path).stem)), scenario_path,
                 None if duration is None else float(duration), axes, tuple(points))


def load_sweep(path: str | Path) -> Sweep:
    return parse_sweep(load_yaml_mapping(Path(path)), str(path))
