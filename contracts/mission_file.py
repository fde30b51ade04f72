"""Mission YAML files (missions/*.yaml) -> ``Mission``; one-line errors naming file and key.

Schema (see missions/plans/paper_helix.yaml)::

    helix: {centre_m: [x, y, z], radius_m, angular_rate_rps, phase_rad, climb_rate_mps,
            yaw_amplitude_rad, yaw_angular_rate_rps, duration_s}
    envelope:
      x: {lower: BOUND, upper: BOUND}      # likewise y, z; all three required
    offsets_m: [[dx, dy, dz], ...]         # optional, one per vehicle
    BOUND = {constant_m, rate_mps?, sines?: [{amplitude_m, angular_rate_rps, phase_rad?}, ...]}
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from contracts.config_error import ConfigError
from contracts.config_values import check_keys as _check_keys
from contracts.config_values import load_yaml_mapping
from contracts.config_values import number as _num
from contracts.config_values import vec3 as _vec3
from contracts.mission import AXES, AxisEnvelope, Bound, Helix, Mission, SineTerm
from contracts.mission_check import check_mission

_HELIX_KEYS = {"centre_m", "radius_m", "angular_rate_rps", "phase_rad", "climb_rate_mps",
               "yaw_amplitude_rad", "yaw_angular_rate_rps", "duration_s"}


def _bound(where: str, d: Any) -> Bound:
    _check_keys(where, d, {"constant_m", "rate_mps", "sines"})
    if "constant_m" not in d:
        raise ConfigError(f"{where}: missing key 'constant_m'")
    sines_raw = d.get("sines", []) or []
    if not isinstance(sines_raw, list):
        raise ConfigError(f"{where}.sines: expected a list of sine terms")
    sines = []
    for k, s in enumerate(sines_raw):
        w = f"{where}.sines[{k}]"
        _check_keys(w, s, {"amplitude_m", "angular_rate_rps", "phase_rad"})
        for req in ("amplitude_m", "angular_rate_rps"):
            if req not in s:
                raise ConfigError(f"{w}: missing key '{req}'")
        sines.append(SineTerm(_num(f"{w}.amplitude_m", s["amplitude_m"]),
                              _num(f"{w}.angular_rate_rps", s["angular_rate_rps"]),
                              _num(f"{w}.phase_rad", s.get("phase_rad", 0.0))))
    return Bound(_num(f"{where}.constant_m", d["constant_m"]),
                 _num(f"{where}.rate_mps", d.get("rate_mps", 0.0)), tuple(sines))


def parse_mission(data: dict, path: str = "<mission>") -> Mission:
    f = path
    _check_keys(f, data, {"helix", "envelope", "offsets_m"})
    for req in ("helix", "envelope"):
        if req not in data:
            raise ConfigError(f"{f}: missing key '{req}'")
    h = _check_keys(f"{f}: helix", data["helix"], _HELIX_KEYS)
    defaults = Helix()
    helix = Helix(
        centre_m=_vec3(f"{f}: helix.centre_m", h.get("centre_m", list(defaults.centre_m))),
        **{k: _num(f"{f}: helix.{k}", h.get(k, getattr(defaults, k))) for k in sorted(_HELIX_KEYS - {"centre_m"})})
    e = _check_keys(f"{f}: envelope", data["envelope"], set(AXES))
    envs = []
    for ax in AXES:
        if ax not in e:
            raise ConfigError(f"{f}: envelope: missing axis '{ax}'")
        a = _check_keys(f"{f}: envelope.{ax}", e[ax], {"lower", "upper"})
        for side in ("lower", "upper"):
            if side not in a:
                raise ConfigError(f"{f}: envelope.{ax}: missing key '{side}'")
        envs.append(AxisEnvelope(_bound(f"{f}: envelope.{ax}.lower", a["lower"]),
                                 _bound(f"{f}: envelope.{ax}.upper", a["upper"])))
    offs = data.get("offsets_m", []) or []
    if not isinstance(offs, list):
        raise ConfigError(f"{f}: offsets_m: expected a list of [dx, dy, dz] per vehicle")
    offsets = tuple(_vec3(f"{f}: offsets_m[{k}]", o) for k, o in enumerate(offs))
    mission = Mission(helix=helix, envelope=(envs[0], envs[1], envs[2]), offsets_m=offsets)
    problems = check_mission(mission)
    if problems:
        raise ConfigError(f"{f}: {problems[0]}")
    return mission


def load_mission(path: str | Path) -> Mission:
    path = Path(path)
    return parse_mission(load_yaml_mapping(path), str(path))
