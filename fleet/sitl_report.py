"""Build the run report of a SITL run from its run records (same schema as the in-process run).

``sim.npz`` (hexa-sim --record): the plant's true state and the applied actuators per physics
step; ``autopilot-<sysid>.npz`` (hexa-autopilot --record): each controller's outputs per
exchange, held over the exchange's physics steps (its events at the exchange's first step), as
the in-process runner records them. Exchanges are matched by their time stamps; a record that
disagrees is an error.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from contracts.mission import Mission
from fleet.history import RunHistory
from fleet.report import vehicle_report


class RecordError(RuntimeError):
    pass


def history_from_records(run_dir: Path, mission: Mission, n_vehicles: int,
                         lost: frozenset[int] = frozenset()) -> tuple[RunHistory, list[tuple[int, int]]]:
    """``lost``: sysids whose autopilot died under ``--on-silent drop``; their controller-side
    arrays stay zero (the plant side is the simulator's record: it held their last command)."""
    sim = np.load(run_dir / "sim.npz")
    t_us = sim["time_us"]
    T = len(t_us)
    K = int(sim["exchange_steps"])
    h = RunHistory.allocate(T, n_vehicles)
    h.n_ticks = T
    h.t_s[:] = (t_us - t_us[0]) / 1e6 if T else t_us
    h.pos_w_m[:] = sim["pos_w_m"]
    h.euler_rad[:] = sim["euler_rad"]
    h.actuators[:] = sim["actuators"]
    ref = np.array([mission.helix.position(t) for t in h.t_s]).reshape(T, 3)
    counts = []
    for i in range(n_vehicles):
        h.ref_w_m[:, i] = ref + np.asarray(mission.offset(i))
        if i + 1 in lost:
            counts.append((0, 0))
            continue
        path = run_dir / f"autopilot-{i + 1}.npz"
        if not path.exists():
            raise RecordError(f"{path}: missing (autopilot sysid {i + 1} wrote no record)")
        a = np.load(path)
        n_x = len(range(0, T, K))  # exchanges in the simulator's record
        if len(a["time_us"]) < n_x or not np.array_equal(a["time_us"][:n_x], t_us[::K]):
            raise RecordError(f"{path}: its exchanges do not match the simulator's record")
        h.att_ref_rad[:, i] = np.repeat(a["att_ref_rad"][:n_x], K, axis=0)[:T]
        h.held_cmd[:, i] = np.repeat(a["held_cmd"][:n_x], K, axis=0)[:T]
        h.events[::K, i] = a["events"][:n_x]
        h.barrier[:, i] = np.repeat(a["barrier"][:n_x], K, axis=0)[:T]
        counts.append((int(a["bus_published"]), int(a["bus_received"])))
    return h, counts


def sitl_run_report(run_dir: Path, mission: Mission, n_vehicles: int, strategy: str,
                    u_limits: list[tuple[float, float, float]], wall_s: float,
                    lost: dict[int, str] | None = None) -> tuple[dict, RunHistory]:
    """``lost``: sysid -> why, for autopilots that died under ``--on-silent drop``: such a
    vehicle's entry is ``{"sysid", "lost"}`` only (its controller figures do not exist)."""
    lost = lost or {}
    h, counts = history_from_records(run_dir, mission, n_vehicles, frozenset(lost))
    vehicles = [{"sysid": i + 1, "lost": lost[i + 1]} if i + 1 in lost
                else vehicle_report(h, mission, i, u_limits[i], *counts[i]) for i in range(n_vehicles)]
    return ({"strategy": strategy, "diverged_at_s": None, "wall_s": wall_s, "run_dir": str(run_dir),
             "real_time_factor": (h.n_ticks * (h.t_s[1] - h.t_s[0]) / wall_s) if h.n_ticks > 1 and wall_s > 0 else None,
             "lost_vehicles": sorted(lost), "vehicles": vehicles}, h)
