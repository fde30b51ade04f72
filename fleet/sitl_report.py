"""Build the run report of a SITL run from its run records (same schema as the in-process run).

``sim.npz`` (hexa-sim --record): the plant's true state and the applied actuators per physics
step; ``autopilot-<sysid>.npz`` (hexa-autopilot --record, autopilot/vehicle_record.py): each
controller's outputs per exchange, held over the exchange's physics steps (its events at the
exchange's first step), and the reference and envelope margins the vehicle flew at every
physics step, as the in-process runner records them. Exchanges are matched by their time
stamps; a record that disagrees is an error.

The paper's run: mission time t = 0 at the first tick, the reference the helix. A whole flight
(the scenario's ``flight`` section): mission time from the shared flight timing
(``autopilot.vehicle_setup.flight_timing``: t = 0 at the helix start), each vehicle's reference
and margins from its own record (NaN while it is idle); the helix figures cover 0 <= t <
duration and ``flight`` holds each vehicle's whole-flight envelope figures
(``fleet.in_process_flight.plan_envelope_figures``), as in process.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from autopilot.vehicle_setup import flight_timing
from contracts.mission import Mission, mission_time_s
from contracts.scenario import Scenario
from fleet.estimator_figures import estimator_error_figures
from fleet.history import RunHistory
from fleet.in_process_flight import flight_outcome, helix_window, plan_envelope_figures
from fleet.report import vehicle_report


class RecordError(RuntimeError):
    pass


def history_from_records(run_dir: Path, scenario: Scenario, mission: Mission, n_vehicles: int,
                         lost: frozenset[int] = frozenset()
                         ) -> tuple[RunHistory, list[tuple[int, int]], np.ndarray, list[dict | None], list | None]:
    """(history, (published, received) per vehicle, margins (T, N, 3, 2) the vehicles flew, each
    vehicle's whole-flight outcome (``flight_outcome``; None without a flight or a record), the
    estimator's error figures on the raw feed (``estimator_error_figures``; None on the state feed)).
    ``lost``: sysids whose autopilot died under ``--on-silent drop``; their controller-side
    arrays stay zero (the plant side is the simulator's record: it held their last command)."""
    sim = np.load(run_dir / "sim.npz")
    t_us = sim["time_us"]
    T = len(t_us)
    K = int(sim["exchange_steps"])
    h = RunHistory.allocate(T, n_vehicles)
    h.n_ticks = T
    whole_flight = scenario.flight is not None
    if whole_flight:
        begin_s = flight_timing(scenario, mission).begin_s
        h.t_s[:] = [mission_time_s(int(t), int(t_us[0])) + begin_s for t in t_us]
    else:
        h.t_s[:] = (t_us - t_us[0]) / 1e6 if T else t_us
    h.pos_w_m[:] = sim["pos_w_m"]
    h.euler_rad[:] = sim["euler_rad"]
    h.actuators[:] = sim["actuators"]
    margins = np.full((T, n_vehicles, 3, 2), np.nan)
    helix = np.array([mission.helix.position(t) for t in h.t_s]).reshape(T, 3) if not whole_flight else None
    counts = []
    outcomes: list[dict | None] = [None] * n_vehicles
    mission_s = (lambda us: mission_time_s(int(us), int(t_us[0])) + begin_s) if whole_flight else None
    n_x = len(range(0, T, K))  # exchanges in the simulator's record
    raw = scenario.fleet.sensors.raw
    estimate = np.full((n_x, n_vehicles, 9), np.nan) if raw else None
    for i in range(n_vehicles):
        offset = np.asarray(mission.offset(i))
        if helix is not None:
            h.ref_w_m[:, i] = helix + offset
        if i + 1 in lost:
            counts.append((0, 0))
            continue
        path = run_dir / f"autopilot-{i + 1}.npz"
        if not path.exists():
            raise RecordError(f"{path}: missing (autopilot sysid {i + 1} wrote no record)")
        a = np.load(path)
        if estimate is not None and "estimate" in a.files:
            estimate[:, i] = a["estimate"][:n_x]
        if len(a["time_us"]) < n_x or not np.array_equal(a["time_us"][:n_x], t_us[::K]):
            raise RecordError(f"{path}: its exchanges do not match the simulator's record")
        h.att_ref_rad[:, i] = np.repeat(a["att_ref_rad"][:n_x], K, axis=0)[:T]
        h.held_cmd[:, i] = np.repeat(a["held_cmd"][:n_x], K, axis=0)[:T]
        h.events[::K, i] = a["events"][:n_x]
        h.barrier[:, i] = np.repeat(a["barrier"][:n_x], K, axis=0)[:T]
        if whole_flight:   # the reference and margins the vehicle flew, per physics step
            h.ref_w_m[:, i] = a["ref_m"][:n_x].reshape(-1, 3)[:T] + offset
            margins[:, i] = a["margins_m"][:n_x].reshape(-1, 3, 2)[:T]
            if "landed" in a.files and "final_pos_w_m" in sim.files:
                battery = None if "battery_soc" not in sim.files else (
                    sim["battery_consumed_mah"][i], sim["battery_soc"][i], sim["battery_min_voltage_v"][i])
                landed_us = int(a["landed_us"])
                outcomes[i] = flight_outcome(
                    a["reached"].tolist(), bool(a["landed"]), None if landed_us < 0 else mission_s(landed_us),
                    bool(a["armed_at_end"]), bool(sim["final_on_ground"][i]), sim["final_pos_w_m"][i],
                    sim["final_vel_w_mps"][i], str(a["final_mode"]),
                    [(mission_s(u), s) for u, s in zip(a["failsafe_us"].tolist(), a["failsafe_text"].tolist())],
                    int(a["fence_breaches"]), int(a["envelope_breaches"]), battery)
        counts.append((int(a["bus_published"]), int(a["bus_received"])))
    figures = None
    if estimate is not None:
        truth = np.concatenate([sim["pos_w_m"][::K], sim["vel_w_mps"][::K], sim["euler_rad"][::K]], axis=2)
        figures = [f for k, f in enumerate(estimator_error_figures(estimate, truth)) if k + 1 not in lost]
    return h, counts, margins, outcomes, figures


def sitl_run_report(run_dir: Path, scenario: Scenario, mission: Mission, n_vehicles: int, strategy: str,
                    u_limits: list[tuple[float, float, float]], wall_s: float,
                    lost: dict[int, str] | None = None) -> tuple[dict, RunHistory]:
    """``lost``: sysid -> why, for autopilots that died under ``--on-silent drop``: such a
    vehicle's entry is ``{"sysid", "lost"}`` only (its controller figures do not exist)."""
    lost = lost or {}
    h, counts, margins, outcomes, estimator = history_from_records(run_dir, scenario, mission, n_vehicles,
                                                                   frozenset(lost))
    hv = h if scenario.flight is None else helix_window(h, mission.helix.duration_s)
    vehicles = [{"sysid": i + 1, "lost": lost[i + 1]} if i + 1 in lost
                else vehicle_report(hv, mission, i, u_limits[i], *counts[i]) for i in range(n_vehicles)]
    dt_s = scenario.fleet.dt_s
    report = {"strategy": strategy, "diverged_at_s": None, "wall_s": wall_s, "run_dir": str(run_dir),
              "real_time_factor": (h.n_ticks * dt_s / wall_s) if h.n_ticks > 1 and wall_s > 0 else None,
              "lost_vehicles": sorted(lost), "vehicles": vehicles}
    if estimator is not None:
        report["estimator"] = estimator
    if scenario.flight is not None:
        report["flight"] = {"helix_figures": "0 <= t < helix duration; take-off and landing in 'flight'",
                            "mission_time_begin_s": float(h.t_s[0]) if h.n_ticks else None,
                            "mission_time_end_s": float(h.t_s[-1]) if h.n_ticks else None,
                            "all_landed": all(o is not None and o["landed"] and not o["armed_at_end"]
                                              for o in outcomes),
                            "vehicles": [{**plan_envelope_figures(h, margins, i), **(outcomes[i] or {})}
                                         for i in range(n_vehicles) if i + 1 not in lost]}
    return report, h
