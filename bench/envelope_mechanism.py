"""What grows first when the cascade leaves a tight envelope: the position loop's
internals recorded at every outer-loop sample of an in-process flight.

    .venv/bin/python bench/envelope_mechanism.py [--scales 0.75,0.9] [--duration 12] [--seed 1]
        [--wind] [--noise] [--set NAME=VALUE ...] [--out runs/mechanism] [--json OUT]

Flies ``missions/scenarios/flight_helix.yaml`` (4 vehicles, cascade, relative trigger) calm and noiseless
unless ``--wind`` / ``--noise``, with the envelope margins scaled about the reference
(fleet/envelope_scale.py). The outer loop is observed by wrapping ``blf_step`` and
``thrust_attitude`` as ``vehicle_controller`` calls them (the controller itself is unchanged).
Per scale it writes ``OUT/scale_S.npz`` (per outer sample, vehicle, axis: t, s1, active
margin k, ξ, a1, s2, Θ̂1, Θ̂2, d̂, ȧ1 estimate, u; per vehicle: roll/pitch reference and
measured, thrust, limited flag) and prints JSON: per case whether and when the run diverged,
per vehicle the first outer sample outside its envelope, the first sample the limits of eq. (25)
bound, and the largest ξ, |Θ̂1| and tilt error (the traces themselves are in the .npz).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import autopilot.control.vehicle_controller as vc  # noqa: E402
from contracts.mission_file import load_mission, parse_mission  # noqa: E402
from contracts.scenario import NoiseConfig, WindConfig, load_scenario  # noqa: E402
from fleet.envelope_scale import scale_envelope  # noqa: E402
from fleet.in_process import run_strategy  # noqa: E402

SCENARIO = ROOT / "missions" / "scenarios" / "flight_helix.yaml"


class Recorder:
    """Wraps the controller's outer-loop functions; one row per (outer sample, vehicle)."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []
        self._axes: list[tuple] = []
        self._blf = vc.blf_step
        self._ta = vc.thrust_attitude
        self._outer = vc._outer

    def install(self) -> None:
        vc.blf_step, vc.thrust_attitude, vc._outer = self.blf_step, self.thrust_attitude, self.outer

    def remove(self) -> None:
        vc.blf_step, vc.thrust_attitude, vc._outer = self._blf, self._ta, self._outer

    def blf_step(self, p, st, eta1, eta2, yd, yd_dot, yd_ddot, margins, m, dt):
        out, new = self._blf(p, st, eta1, eta2, yd, yd_dot, yd_ddot, margins, m, dt)
        k = margins[1] if out.s1_m > 0.0 else margins[0]
        self._axes.append((out.s1_m, k, out.xi, out.a1_mps, out.s2_mps, st.theta1, st.theta2, st.d_hat,
                           out.a1_dot, out.u_n, out.cbar))
        return out, new

    def thrust_attitude(self, *a, **kw):
        r = self._ta(*a, **kw)
        self._ta_out = r
        return r

    def outer(self, cfg, sp, meas, ref, dt):
        self._axes = []
        hold, new = self._outer(cfg, sp, meas, ref, dt)
        ta = self._ta_out
        self.rows.append((cfg.instance, self._axes, (ta[1], ta[2]), (meas.euler_rad[0], meas.euler_rad[1]), ta[0],
                          bool(ta[3])))
        return hold, new


def constant_margin_mission(path: str, k_m: float):
    """The scenario's mission with the x and y envelopes replaced by constant margins ``k_m``
    on both sides of the helix reference (a frozen barrier gain ξ = 1/k² on the reference)."""
    data = yaml.safe_load(Path(path).read_text())
    h = data["helix"]
    r, w, ph = h["radius_m"], h["angular_rate_rps"], h.get("phase_rad", 0.0)
    for axis, phase in (("x", ph), ("y", ph + math.pi / 2)):  # x_d = r sin(wt + ph), y_d = r cos(wt + ph)
        c = h["centre_m"][0 if axis == "x" else 1]
        sine = [{"amplitude_m": r, "angular_rate_rps": w, "phase_rad": phase}]
        data["envelope"][axis] = {"lower": {"constant_m": c - k_m, "sines": sine},
                                  "upper": {"constant_m": c + k_m, "sines": sine}}
    return parse_mission(data, path)


def fly(scale: float, duration: float, seed: int, wind: bool, noise: bool, overrides: dict,
        constant_margin_m: float | None = None) -> tuple[dict, Recorder]:
    sc = load_scenario(SCENARIO)
    fleet = dataclasses.replace(sc.fleet, seed=seed,
                                wind=sc.fleet.wind if wind else WindConfig(),
                                noise=sc.fleet.noise if noise else NoiseConfig())
    sc = dataclasses.replace(sc, fleet=fleet)
    if constant_margin_m is None:
        mission = scale_envelope(load_mission(sc.mission_path), scale)
    else:
        mission = constant_margin_mission(sc.mission_path, constant_margin_m)
    rec = Recorder()
    rec.install()
    try:
        report, _ = run_strategy(sc, mission, "relative", duration, extra_overrides=overrides or None)
    finally:
        rec.remove()
    return report, rec


def arrays(rec: Recorder, n: int, dt_outer: float) -> dict[str, np.ndarray]:
    per = [[r for r in rec.rows if r[0] == i] for i in range(n)]
    T = min(len(p) for p in per)
    ax = np.array([[p[k][1] for p in per] for k in range(T)])  # (T, n, 3, 11)
    names = ("s1_m", "k_m", "xi", "a1_mps", "s2_mps", "theta1", "theta2", "d_hat", "a1_dot", "u_n", "cbar")
    out = {name: ax[..., j] for j, name in enumerate(names)}
    out["t_s"] = np.arange(T) * dt_outer
    out["tilt_ref_rad"] = np.array([[p[k][2] for p in per] for k in range(T)])
    out["tilt_rad"] = np.array([[p[k][3] for p in per] for k in range(T)])
    out["thrust_n"] = np.array([[p[k][4] for p in per] for k in range(T)])
    out["limited"] = np.array([[p[k][5] for p in per] for k in range(T)])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scales", default="0.75,0.9")
    ap.add_argument("--duration", type=float, default=12.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--wind", action="store_true")
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--constant-margins", metavar="K1,K2,...",
                    help="instead of --scales: x/y envelopes of constant margins K [m] about the reference")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "mechanism")
    ap.add_argument("--json")
    a = ap.parse_args()
    overrides = {kv.split("=")[0]: float(kv.split("=")[1]) for kv in a.set}
    a.out.mkdir(parents=True, exist_ok=True)
    result: dict = {"bench": "envelope_mechanism", "wind": a.wind, "noise": a.noise, "seed": a.seed,
                    "overrides": overrides, "scales": {}}
    cases = ([("k", float(v)) for v in a.constant_margins.split(",")] if a.constant_margins
             else [("scale", float(v)) for v in a.scales.split(",")])
    for kind, s in cases:
        report, rec = fly(s, a.duration, a.seed, a.wind, a.noise, overrides, s if kind == "k" else None)
        n = len(report["vehicles"])
        dt_outer = 0.02
        d = arrays(rec, n, dt_outer)
        np.savez_compressed(a.out / f"{kind}_{s:g}.npz", **d)
        t = d["t_s"]
        per_vehicle = []
        for i in range(n):
            frac = np.abs(d["s1_m"][:, i, :]) / np.maximum(d["k_m"][:, i, :], 1e-9)
            out_idx = np.flatnonzero(np.any(frac >= 1.0, axis=1))
            per_vehicle.append({
                "vehicle": i + 1,
                "diverged_at_s": report.get("diverged_at_s"),
                "first_violation_s": float(t[out_idx[0]]) if out_idx.size else None,
                "max_xi": float(d["xi"][:, i, :].max()),
                "max_theta1": float(np.abs(d["theta1"][:, i, :]).max()),
                "max_tilt_error_rad": float(np.abs(d["tilt_rad"][:, i, :] - d["tilt_ref_rad"][:, i, :]).max()),
                "limited_first_s": float(t[np.flatnonzero(d["limited"][:, i])[0]]) if d["limited"][:, i].any() else None,
            })
        result["scales"][f"{kind} {s:g}"] = {"diverged_at_s": report.get("diverged_at_s"), "vehicles": per_vehicle}
    text = json.dumps(result, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
