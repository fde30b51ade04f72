"""One point of a sweep, flown in process on a worker (pure function of its spec): the same
runner and report as ``hexa-fleet run --in-process``, flattened into one result row.

A point that diverges is a result (status ``diverged``, with the time); one that cannot be
flown is a result too (status ``error`` with the one-line reason): never a crash of the sweep.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from contracts.config_error import ConfigError
from contracts.mission_file import load_mission
from contracts.scenario import parse_scenario
from fleet.envelope_scale import scale_envelope
from fleet.in_process import flight_duration_s, run_strategy
from fleet.sweep_file import SweepPoint

AXES = ("x", "y", "z")
CHANNELS = ("roll", "pitch", "yaw")


def _shortest_inter_event_s(events: np.ndarray, dt_s: float) -> list[float | None]:
    """Per channel: the shortest time between two events of one vehicle, over the fleet."""
    out: list[float | None] = []
    for q in range(3):
        gaps = [np.diff(np.flatnonzero(events[:, i, q])).min() for i in range(events.shape[1])
                if np.count_nonzero(events[:, i, q]) > 1]
        out.append(float(min(gaps) * dt_s) if gaps else None)
    return out


def figures(report: dict, events: np.ndarray, dt_s: float) -> dict[str, Any]:
    """The row's figures from a run report (fleet worst case first, then per vehicle lists)."""
    vs = report["vehicles"]
    row: dict[str, Any] = {}
    for n, ax in enumerate(AXES):
        row[f"violations_{ax}"] = sum(v["envelope_violations"][ax] for v in vs)
        row[f"worst_margin_{ax}"] = min(v["min_normalised_margin"][ax] for v in vs)
        row[f"max_abs_error_m_{ax}"] = max(v["max_abs_error_m"][ax] for v in vs)
        row[f"max_rms_error_m_{ax}"] = max(v["rms_error_m"][ax] for v in vs)
    row["worst_margin"] = min(row[f"worst_margin_{ax}"] for ax in AXES)
    shortest = _shortest_inter_event_s(events, dt_s)
    for q, ch in enumerate(CHANNELS):
        row[f"events_{ch}"] = sum(v["events"][ch] for v in vs)
        row[f"max_event_fraction_{ch}"] = max(v["event_fraction"][ch] for v in vs)
        row[f"shortest_inter_event_s_{ch}"] = shortest[q]
    row["neighbour_sent"] = sum(v["neighbour_messages"]["sent"] for v in vs)
    row["neighbour_received"] = sum(v["neighbour_messages"]["received"] for v in vs)
    row["vehicle_violations"] = [sum(v["envelope_violations"].values()) for v in vs]
    row["vehicle_worst_margin"] = [min(v["min_normalised_margin"].values()) for v in vs]
    row["samples"] = vs[0]["samples"] if vs else 0
    est = [e for e in report.get("estimator") or () if e["position_m"]["rms"] is not None]
    for key, name in (("position_m", "position_m"), ("velocity_mps", "velocity_mps"), ("attitude_rad", "attitude_rad")):
        # the raw feed's estimator against the truth, fleet worst case (None on the state feed)
        row[f"estimator_max_rms_{name}"] = max((e[key]["rms"] for e in est), default=None)
        row[f"estimator_max_{name}"] = max((e[key]["max"] for e in est), default=None)
    return row


def run_point(point: SweepPoint) -> dict[str, Any]:
    """Fly ``point``; the row holds its axis values, status and figures (or the error)."""
    row: dict[str, Any] = {"index": point.index, **{name: v for name, v in point.values}}
    t0 = time.perf_counter()
    try:
        sc = parse_scenario(point.scenario_data, point.scenario_path)
        mission = load_mission(sc.mission_path)
        if point.envelope_scale != 1.0:
            mission = scale_envelope(mission, point.envelope_scale)
        duration = flight_duration_s(sc, mission, point.duration_s)
        report, hist = run_strategy(sc, mission, point.strategy, duration, extra_overrides=point.overrides)
    except (ConfigError, ValueError, ArithmeticError) as err:  # a result of the point, one line
        return {**row, "status": "error", "error": f"{type(err).__name__}: {err}".splitlines()[0],
                "diverged_at_s": None,
                "wall_s": time.perf_counter() - t0}
    row["status"] = "ok" if report["diverged_at_s"] is None else "diverged"
    row["diverged_at_s"] = report["diverged_at_s"]
    row["error"] = None
    row.update(figures(report, hist.events, sc.fleet.dt_s))
    row["wall_s"] = time.perf_counter() - t0
    return row
