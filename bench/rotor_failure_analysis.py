"""Which single-rotor failures an airframe survives: control authority and static hover per
failed rotor, for the airframe's spin layout and others (docs/rotor_failure.md).

    .venv/bin/python bench/rotor_failure_analysis.py [--airframe hexa_2kg] [--layouts PNPNPN,PPNNPN]
        [--json OUT]

Prints JSON: per layout (P = clockwise seen from above, in rotor order) and per case ("none"
and failed rotor "1".."6", 1-based as PX4's motor instances):

  acai_n_nm:           available control authority index of Du et al. in all four axes
                       (U1 [N], U2..U4 [N·m]) at the hover wrench (m g, 0, 0, 0), thrusts ≥ 0
                       (w ∈ [0, Ω_max²]: the unidirectional case of the paper)
  acai_idle_n_nm:      the same with the airframe's idle floor w ≥ Ω_min²
  acai_yaw_free_n_nm:  the index in thrust, roll and pitch only (yaw given up), idle floor
  full_control:        acai_idle_n_nm > 0 (a neighbourhood of hover in all four axes)
  hover_yaw_free:      acai_yaw_free_n_nm > 0 (hover with yaw given up)
  max_command_full:    smallest largest rotor command c ∈ [0, 1] of a hover holding yaw torque
                       0 (null if none exists; above 1: beyond the rotor limits)
  max_command_yaw_free: the same with yaw free
  hover_yaw_torque_nm: [min, max] yaw torque of the hovers within the rotor limits
  yaw_rate_given_up_rps: steady yaw rate under the least |yaw torque| of those hovers with the
                       airframe's yaw damping d_ψ (0 when yaw torque 0 is reachable)
  allocation:          the failed-rotor allocation at the hover wrench: whether it keeps yaw,
                       its largest rotor command and its yaw torque
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from autopilot.control.control_authority import (available_control_authority,  # noqa: E402
                                                 hover_yaw_torque_range, min_max_hover,
                                                 rotor_limits_with_failures)
from autopilot.control.failed_rotor_allocation import allocate, build_failed_rotor_allocation  # noqa: E402
from autopilot.vehicle_setup import airframe_mixer  # noqa: E402
from contracts.airframe import Airframe, load_airframe, with_spin_layout  # noqa: E402
from contracts.config_error import ConfigError  # noqa: E402


def _command(af: Airframe, w: float) -> float:
    lo, hi = af.rotor_speed_min_radps, af.rotor_speed_max_radps
    return (math.sqrt(max(w, 0.0)) - lo) / (hi - lo)


def _r(x: float, digits: int = 5) -> float:
    """Rounded for reading; |x| < 1e-12 (rounding of an exact zero) prints as 0."""
    return 0.0 if abs(x) < 1e-12 else float(f"{x:.{digits}g}")


def analyse_case(af: Airframe, healthy: np.ndarray) -> dict:
    b = af.mixing_matrix()
    n = af.n_rotors
    w_idle = np.full(n, af.rotor_speed_min_radps ** 2)
    w_max = np.full(n, af.rotor_speed_max_radps ** 2)
    g = np.array([af.weight_n(), 0.0, 0.0, 0.0])
    lo0, hi0 = rotor_limits_with_failures(np.zeros(n), w_max, healthy)
    lo, hi = rotor_limits_with_failures(w_idle, w_max, healthy)
    acai = available_control_authority(b, lo0, hi0, g)
    acai_idle = available_control_authority(b, lo, hi, g)
    acai3 = available_control_authority(b[:3], lo, hi, g[:3])
    full = min_max_hover(b, lo, hi, g)
    free = min_max_hover(b, lo, hi, g, axes=(0, 1, 2))
    yaw = hover_yaw_torque_range(b, lo, hi, g)
    d_yaw = abs(af.damping_torque_coeff_nmsprad[2])
    least = None if yaw is None else (0.0 if yaw[0] <= 0.0 <= yaw[1] else min(abs(yaw[0]), abs(yaw[1])))
    alloc = build_failed_rotor_allocation(airframe_mixer(af), healthy, af.weight_n())
    w, cmd, applied, *_ = allocate(alloc, af.weight_n(), 0.0, 0.0, 0.0)
    return {
        "acai_n_nm": _r(acai), "acai_idle_n_nm": _r(acai_idle), "acai_yaw_free_n_nm": _r(acai3),
        "full_control": bool(acai_idle > 1e-9), "hover_yaw_free": bool(acai3 > 1e-9),
        "max_command_full": None if full is None else _r(_command(af, full.max()), 4),
        "max_command_yaw_free": None if free is None else _r(_command(af, free.max()), 4),
        "hover_yaw_torque_nm": None if yaw is None else [_r(yaw[0], 4), _r(yaw[1], 4)],
        "yaw_rate_given_up_rps": None if least is None or d_yaw == 0.0 else _r(least / d_yaw, 3),
        "allocation": {"keeps_yaw": alloc.keeps_yaw, "max_command": _r(float(cmd.max()), 4),
                       "yaw_torque_nm": _r(float(applied[3]), 4)},
    }


def analyse(af: Airframe, layouts: list[str]) -> dict:
    out = {"airframe": af.name, "hover_command": _r(af.hover_command(), 4), "layouts": {}}
    for layout in layouts:
        a = with_spin_layout(af, layout, where="--layouts")
        cases = {"none": analyse_case(a, np.ones(a.n_rotors, bool))}
        for r in range(a.n_rotors):
            healthy = np.ones(a.n_rotors, bool)
            healthy[r] = False
            cases[str(r + 1)] = analyse_case(a, healthy)
        out["layouts"][a.spin_layout()] = cases
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--airframe", default="hexa_2kg", help="built-in airframe name or YAML path")
    ap.add_argument("--layouts", default=None,
                    help="comma-separated spin layouts (P/N per rotor); default: the airframe's and PPNNPN")
    ap.add_argument("--json", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    try:
        af = load_airframe(args.airframe)
        layouts = args.layouts.split(",") if args.layouts else [af.spin_layout(), "PPNNPN"]
        result = analyse(af, layouts)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
