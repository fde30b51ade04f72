"""Whole flights in the in-process runner: the scenario's ``flight`` section (take-off ->
helix -> landing), one ``FlightManager`` per vehicle exactly as the SITL autopilot runs it.

Rules (the same as autopilot/mission/flight_manager.py, which decides everything):
  * every vehicle autostarts its mission at tick 0 and plans from its measured pose (the wire's
    float32 state) and ground contact; a vehicle resting on the ground takes off;
  * the fleet shares one mission clock: a vehicle whose plan is shorter before the helix gets a
    longer spin-up hold, so every helix starts at the same tick (mission time t = 0): the helix
    lead from the scenario's spawn poses, as each SITL autopilot pads (autopilot/vehicle_setup.py
    ``flight_timing``);
  * a vehicle that has landed disarms: its controller is idle (rotors stopped) and reset;
  * the run ends when every vehicle has landed and disarmed, or ``settle_s`` after the longest
    plan's end (``flight_timing``), or at ``duration_s`` of sim time when the run is given one;
  * failsafes (autopilot/mission/failsafe.py) run per vehicle after each exchange's controller step,
    as in the SITL autopilot: the fence and the link loss come from ``FleetFailsafeSetup`` (the
    in-process runner has no ground link: a link loss is injected at a mission time), the
    actions from each vehicle's parameters; a mode a failsafe asks for is flown from the next
    exchange. The run still ends at the nominal plans' end + ``settle_s`` at the latest.
Report: the standard per-vehicle figures (``vehicles``) cover the helix only, 0 <= t < duration,
against the helix envelope; ``flight`` reports the whole flight per vehicle: plan-envelope
violations and margins (transit + helix envelope, i.e. the margins the controller flew), errors,
events, MISSION_ITEM_REACHED order, landing time and final state, the failsafe texts with
their mission times, fence and envelope breach counts and the final mode, and the battery use
(the pack's true state, simulator/battery.py: charge drawn [mAh], state of charge at the end
[%], lowest terminal voltage of any physics step [V]; None without a battery).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from autopilot.mission.failsafe import Failsafes
from autopilot.mission.geofence import NO_FENCE, Geofence
from autopilot.control.vehicle_controller import VehicleControllerConfig
from autopilot.mission.flight_manager import FlightManager
from autopilot.vehicle_setup import FlightTiming
from contracts.mission import Mission, MissionSample, mission_time_s
from contracts.scenario import FlightConfig
from fleet.history import RunHistory

@dataclass(frozen=True)
class FleetFailsafeSetup:
    """Failsafe inputs of an in-process flight, by vehicle index: the fence (W) and the mission
    time [s] at which the vehicle's ground-station link is declared lost."""

    fences: Mapping[int, Geofence] = field(default_factory=dict)
    link_lost_at_s: Mapping[int, float] = field(default_factory=dict)


class FleetFlight:
    """Per-vehicle flight managers of one in-process run, and their record."""

    def __init__(self, timing: FlightTiming, fc: FlightConfig, mission: Mission,
                 configs: list[VehicleControllerConfig], failsafe: FleetFailsafeSetup | None = None) -> None:
        self.fc = fc
        setup = failsafe or FleetFailsafeSetup()
        self.failsafes = [Failsafes(c.params.failsafe, setup.fences.get(i, NO_FENCE)) for i, c in enumerate(configs)]
        self.link_lost_at_s = dict(setup.link_lost_at_s)
        self.failsafe_log: list[list[tuple[float, str]]] = [[] for _ in configs]
        self.mission = mission
        n = len(configs)
        self.begin_s = timing.begin_s   # mission time of tick 0 (vehicle_setup.flight_timing)
        self.start_us: int | None = None
        self.managers = [FlightManager(mission, autostart=True, options=timing.options, takeoff=fc.takeoff,
                                       land=fc.land, offset_m=c.offset_m, acceptance_m=c.params.nav_acceptance_m,
                                       helix_lead_s=timing.helix_lead_s)
                         for c in configs]
        self.offsets = np.array([c.offset_m for c in configs], dtype=float)
        self.n = n
        self.rec_t: list[float] = []
        self.rec_ref: list[list] = []
        self.rec_margin: list[list] = []
        self.landed_at: list[float | None] = [None] * n
        self.reached: list[list[int]] = [[] for _ in range(n)]

    @property
    def finished(self) -> bool:
        """Every vehicle has landed and disarmed."""
        return all(m.landed and not m.armed for m in self.managers)

    def record_exchange(self, time_us: int, refs: list[MissionSample | None]) -> None:
        """The references the vehicles flew at this exchange (None: idle; ``VehicleTick.ref``),
        with each manager's progress, recorded for the report."""
        if self.start_us is None:
            self.start_us = time_us
        t = mission_time_s(time_us, self.start_us) + self.begin_s
        for i, m in enumerate(self.managers):
            m.notes.clear()
            if m.reached:
                self.reached[i].extend(m.reached)
                m.reached.clear()
            if m.landed and self.landed_at[i] is None:
                self.landed_at[i] = t
        self._record(t, refs)

    def after_step(self, time_us: int, vehicles: list, batteries: list | None = None) -> None:
        """Each vehicle's failsafes after its controller step (``VehicleTick.after``, module rules)
        on the pose it flew, an injected link loss first; ``batteries``: each vehicle's latest BatteryState (None: the
        plant has none)."""
        t = mission_time_s(time_us, self.start_us) + self.begin_s
        for i, (fs, vt) in enumerate(zip(self.failsafes, vehicles)):
            lost_at = self.link_lost_at_s.get(i)
            if lost_at is not None and t >= lost_at and not fs.link_lost:
                fs.on_link_lost(0.0)
                self.failsafe_log[i].append((t, "ground station link lost (injected)"))
            b = batteries[i] if batteries is not None else None
            pos = vt.meas.pos_w_m if vt.meas is not None else (0.0, 0.0, 0.0)   # only read while flying
            texts = vt.after(time_us, pos, b.remaining_frac if b is not None else None)
            self.failsafe_log[i].extend((t, text) for _, text in texts)

    def between(self, time_us: int) -> list[MissionSample | None]:
        """Each vehicle's planned reference at a physics step between two exchanges (the
        controllers are not run there), recorded for the report like ``refs``."""
        t = mission_time_s(time_us, self.start_us) + self.begin_s
        out = [m.planned_sample(time_us) for m in self.managers]
        self._record(t, out)
        return out

    def _record(self, t: float, out: list[MissionSample | None]) -> None:
        self.rec_t.append(t)
        self.rec_ref.append([r.pos_m if r is not None else (math.nan,) * 3 for r in out])
        self.rec_margin.append([tuple((g[0], g[1]) for g in r.margins) if r is not None else ((math.nan,) * 2,) * 3
                                for r in out])

    def ref_positions(self, refs: list[MissionSample | None], true_pos: np.ndarray) -> np.ndarray:
        """(N, 3) references with offsets; an idle vehicle counts as on its reference."""
        return np.array([np.asarray(r.pos_m) + self.offsets[i] if r is not None else true_pos[i]
                         for i, r in enumerate(refs)])

    def fill(self, hist: RunHistory, ticks: int) -> None:
        """Mission time and references (with offsets; NaN while idle) into the history."""
        hist.t_s[:ticks] = self.rec_t[:ticks]
        hist.ref_w_m[:ticks] = np.asarray(self.rec_ref[:ticks]) + self.offsets[None, :, :]

    def helix_window(self, h: RunHistory) -> RunHistory:
        """The samples of the helix, 0 <= t < duration (what the helix figures cover)."""
        return helix_window(h, self.mission.helix.duration_s)

    def report(self, h: RunHistory, final_state, battery=None) -> dict:
        """The whole-flight figures per vehicle (module docstring); ``battery``: the run's
        ``FleetBattery`` at the end, or None."""
        T = h.n_ticks
        margins = np.asarray(self.rec_margin[:T], dtype=float)     # (T, N, 3, 2): k_a, k_b
        out = []
        for i in range(self.n):
            m = self.managers[i]
            out.append({**plan_envelope_figures(h, margins, i), **flight_outcome(
                self.reached[i], m.landed, self.landed_at[i], m.armed, final_state.on_ground[i],
                final_state.pos_w_m[i], final_state.vel_w_mps[i], m.mode.name, self.failsafe_log[i],
                self.failsafes[i].breach_count, self.failsafes[i].envelope_episodes,
                None if battery is None else (battery.consumed_mah[i], battery.soc[i], battery.min_voltage_v[i]))})
        return {"helix_figures": "0 <= t < helix duration; take-off and landing in 'flight'",
                "mission_time_begin_s": float(h.t_s[0]) if T else None,
                "mission_time_end_s": float(h.t_s[-1]) if T else None,
                "all_landed": self.finished, "vehicles": out}


def helix_window(h: RunHistory, duration_s: float) -> RunHistory:
    """The samples of the helix, 0 <= t < duration (what the helix figures cover)."""
    k = np.flatnonzero((h.t_s >= 0.0) & (h.t_s < duration_s))
    a, b = (int(k[0]), int(k[-1]) + 1) if len(k) else (0, 0)
    return RunHistory(h.t_s[a:b], h.pos_w_m[a:b], h.ref_w_m[a:b], h.euler_rad[a:b], h.att_ref_rad[a:b],
                      h.held_cmd[a:b], h.events[a:b], h.actuators[a:b], h.barrier[a:b], b - a)


def plan_envelope_figures(h: RunHistory, margins: np.ndarray, i: int) -> dict:
    """Vehicle i's whole-flight envelope figures against the margins it flew: ``margins`` (T, N,
    3, 2) its (k_a, k_b) per sample and axis, NaN while idle (disarmed); ``h.ref_w_m`` its reference
    (NaN while idle). The same for the in-process and the SITL report."""
    a = np.isfinite(h.ref_w_m[:, i, 0])                       # armed: the vehicle flew a reference
    si = (h.pos_w_m - h.ref_w_m)[a, i, :]
    ka, kb = margins[a, i, :, 0], margins[a, i, :, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(si > 0.0, 1.0 - si / kb, 1.0 + si / ka)
    viol = ((si <= -ka) | (si >= kb)).sum(axis=0) if a.any() else np.zeros(3)
    return {
        "sysid": i + 1,
        "armed_samples": int(a.sum()),
        "plan_envelope_violations": {ax: int(viol[n]) for n, ax in enumerate("xyz")},
        "min_plan_margin": {ax: float(frac[:, n].min()) if a.any() else None for n, ax in enumerate("xyz")},
        "max_abs_error_m": {ax: float(np.abs(si[:, n]).max()) if a.any() else None for n, ax in enumerate("xyz")},
        "events": {c: int(h.events[:, i, q].sum()) for q, c in enumerate(("roll", "pitch", "yaw"))},
    }


def flight_outcome(reached, landed, landed_at_s, armed_at_end, final_on_ground, final_pos_w_m, final_vel_w_mps,
                   final_mode: str, failsafe_log, fence_breaches, envelope_breaches, battery) -> dict:
    """How vehicle i's whole flight ended, the same for the in-process and the SITL report:
    ``failsafe_log`` its (mission time [s], text) failsafe texts, ``battery`` (charge drawn
    [mAh], state of charge [-], lowest voltage [V]) of its pack or None."""
    return {
        "reached": [int(q) for q in reached],
        "landed": bool(landed),
        "landed_at_s": None if landed_at_s is None else float(landed_at_s),
        "armed_at_end": bool(armed_at_end),
        "final_on_ground": bool(final_on_ground),
        "final_pos_w_m": [float(v) for v in final_pos_w_m],
        "final_speed_mps": float(np.linalg.norm(final_vel_w_mps)),
        "final_mode": final_mode,
        "failsafe": [{"t_s": round(float(t), 3), "text": str(text)} for t, text in failsafe_log],
        "fence_breaches": int(fence_breaches),
        "envelope_breaches": int(envelope_breaches),
        "battery": None if battery is None else {
            "consumed_mah": float(battery[0]), "final_remaining_pct": float(100.0 * battery[1]),
            "min_voltage_v": float(battery[2])},
    }
