"""Plan files of the ground station: mission YAML or items JSON <-> MISSION_ITEM_INT lists (pure).

- ``*.yaml`` / ``*.yml``: a hexafleet mission (schema in contracts/mission_file.py), validated
  with one-line errors; encoded per contracts/ground/MISSION_ITEMS.md.
- ``*.json``: the raw plan, ``{"mission_type": 0, "items": [{seq, frame, command, current,
  autocontinue, param1..param4, x, y, z}, ...]}``, every wire field verbatim; NaN is written
  as null (JSON has no NaN). Used to upload plans the YAML schema cannot express (nav items,
  FENCE / RALLY plans with ``mission_type: 1`` / ``2``, deliberately invalid plans) and to keep a download
  exactly as the vehicle returned it.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from contracts.config_error import ConfigError
from contracts.ground.mission_items import Item, decode_plan, encode_plan
from contracts.mission import AXES, Bound, Mission
from contracts.mission_file import load_mission

_FLOAT_FIELDS = ("param1", "param2", "param3", "param4", "z")
_INT_FIELDS = ("seq", "frame", "command", "current", "autocontinue", "x", "y")
_RANGES = {"seq": (0, 65535), "frame": (0, 255), "command": (0, 65535), "current": (0, 255),
           "autocontinue": (0, 255), "x": (-2**31, 2**31 - 1), "y": (-2**31, 2**31 - 1)}


def _is_yaml(path: Path) -> bool:
    return path.suffix.lower() in (".yaml", ".yml")


def load_plan(path: str | Path) -> list[Item]:
    """The items of a mission YAML or items JSON file; ConfigError naming file/key on problems."""
    path = Path(path)
    if _is_yaml(path):
        return encode_plan(load_mission(path))
    if path.suffix.lower() == ".json":
        return load_items_json(path)
    raise ConfigError(f"{path}: unknown plan file type (expected .yaml, .yml or .json)")


def _json_num(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


def item_to_dict(it: Item) -> dict[str, Any]:
    d: dict[str, Any] = {k: int(getattr(it, k)) for k in _INT_FIELDS}
    d.update({k: _json_num(float(getattr(it, k))) for k in _FLOAT_FIELDS})
    return d


def items_to_json(items: Sequence[Item], mission_type: int | None = None) -> str:
    """The items as plan JSON; ``mission_type`` None: the items' own (0 for no items)."""
    if mission_type is None:
        mission_type = int(items[0].mission_type) if items else 0
    return json.dumps({"mission_type": mission_type, "items": [item_to_dict(it) for it in items]},
                      indent=1, allow_nan=False) + "\n"


def _item_from_dict(where: str, d: Any, mission_type: int) -> Item:
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected a mapping of item fields")
    unknown = set(d) - set(_INT_FIELDS) - set(_FLOAT_FIELDS)
    if unknown:
        raise ConfigError(f"{where}: unknown key '{sorted(unknown)[0]}'")
    vals: dict[str, Any] = {}
    for k in _INT_FIELDS:
        if k not in d:
            if k in ("current", "x", "y"):
                vals[k] = 0
                continue
            if k == "autocontinue":
                vals[k] = 1
                continue
            raise ConfigError(f"{where}: missing key '{k}'")
        v = d[k]
        lo, hi = _RANGES[k]
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"{where}.{k}: expected an integer in {lo}..{hi}, got {v!r}")
        vals[k] = v
    for k in _FLOAT_FIELDS:
        v = d.get(k, 0.0)
        if v is None:
            vals[k] = math.nan
        elif isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"{where}.{k}: expected a number or null (NaN), got {v!r}")
        else:
            vals[k] = float(v)
    return Item(0, 0, vals["seq"], vals["frame"], vals["command"], vals["current"], vals["autocontinue"],
                vals["param1"], vals["param2"], vals["param3"], vals["param4"], vals["x"], vals["y"], vals["z"],
                mission_type)


def load_items_json(path: str | Path) -> list[Item]:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ConfigError(f"{path}: not a readable JSON file ({err})") from None
    if not isinstance(data, dict) or "items" not in data:
        raise ConfigError(f"{path}: expected a mapping with key 'items'")
    unknown = set(data) - {"items", "mission_type"}
    if unknown:
        raise ConfigError(f"{path}: unknown key '{sorted(unknown)[0]}'")
    mtype = data.get("mission_type", 0)
    if isinstance(mtype, bool) or mtype not in (0, 1, 2):
        raise ConfigError(f"{path}: mission_type: expected 0 (MISSION), 1 (FENCE) or 2 (RALLY), got {mtype!r}")
    if not isinstance(data["items"], list):
        raise ConfigError(f"{path}: items: expected a list")
    return [_item_from_dict(f"{path}: items[{k}]", d, mtype) for k, d in enumerate(data["items"])]


# ----------------------------------------------------------------------------- mission YAML

def _bound_dict(b: Bound) -> dict[str, Any]:
    d: dict[str, Any] = {"constant_m": b.constant_m}
    if b.rate_mps:
        d["rate_mps"] = b.rate_mps
    if b.sines:
        d["sines"] = [{"amplitude_m": s.amplitude_m, "angular_rate_rps": s.angular_rate_rps,
                       "phase_rad": s.phase_rad} for s in b.sines]
    return d


def mission_to_dict(mission: Mission) -> dict[str, Any]:
    """The mission-YAML mapping of ``mission`` (inverse of contracts/mission_file.parse_mission)."""
    h = mission.helix
    d: dict[str, Any] = {
        "helix": {"centre_m": list(h.centre_m), "radius_m": h.radius_m, "angular_rate_rps": h.angular_rate_rps,
                  "phase_rad": h.phase_rad, "climb_rate_mps": h.climb_rate_mps,
                  "yaw_amplitude_rad": h.yaw_amplitude_rad, "yaw_angular_rate_rps": h.yaw_angular_rate_rps,
                  "duration_s": h.duration_s},
        "envelope": {ax: {"lower": _bound_dict(e.lower), "upper": _bound_dict(e.upper)}
                     for ax, e in zip(AXES, mission.envelope)},
    }
    if mission.offsets_m:
        d["offsets_m"] = [list(o) for o in mission.offsets_m]
    return d


def save_plan(path: str | Path, items: Sequence[Item]) -> None:
    """Write a downloaded plan: ``.json`` verbatim; ``.yaml`` as a mission (hexafleet plans
    without nav items only: the YAML schema has no place for them)."""
    path = Path(path)
    if path.suffix.lower() == ".json":
        path.write_text(items_to_json(items))
        return
    if not _is_yaml(path):
        raise ConfigError(f"{path}: unknown plan file type (expected .yaml, .yml or .json)")
    if items and items[0].mission_type != 0:
        raise ConfigError(f"{path}: a FENCE or RALLY plan has no YAML form: save it as .json")
    mission, nav = decode_plan(items)
    if mission is None or nav:
        raise ConfigError(f"{path}: the vehicle's plan has {len(nav)} nav item(s) and "
                          f"{'a' if mission else 'no'} helix: save it as .json")
    path.write_text(yaml.safe_dump(mission_to_dict(mission), sort_keys=False))
