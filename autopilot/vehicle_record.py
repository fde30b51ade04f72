"""The autopilot's run record (the controller side of a SITL report), written as .npz.

Per exchange (X exchanges): time_us (X,), att_ref_rad (X, 3) = y_{i,0}, held_cmd (X, 3) =
theta_{i,q}, events (X, 3) bool, barrier (X, 3) bool. Per physics step of each exchange (K steps,
the exchange's own first): what the vehicle flew — ref_m (X, K, 3) its reference without the
offset [m] and margins_m (X, K, 3, 2) its envelope margins (k_a, k_b) per axis [m], NaN while
idle; the steps after the first are the
plan in force sampled without acting on it (``FlightManager.planned_sample``), as the in-process
runner records them. Scalars: sysid, exchange_steps, bus_published, bus_received (neighbour
messages that entered the computation, the in-process runner's definition). On the raw feed
also estimate (X, 9): the pose the vehicle flew on — W position, velocity, Euler angles — NaN
before its navigator aligned.

The flight's outcome (with a flight manager; what the in-process runner reports per vehicle):
landed, landed_us (the exchange at which the flight manager confirmed the touchdown; -1 if it did
not), armed_at_end, final_mode, reached (MISSION_ITEM_REACHED seqs in order), failsafe_us and
failsafe_text (each failsafe text with the exchange it came at), fence_breaches,
envelope_breaches.
"""
from __future__ import annotations

import math
import os

import numpy as np

from autopilot.control.vehicle_controller import VehicleControllerOutput
from contracts.mission import MissionSample

_IDLE_ROW = ((math.nan,) * 3, ((math.nan, math.nan),) * 3)


def _row(ref: MissionSample | None):
    if ref is None:
        return _IDLE_ROW
    m = ref.margins
    return ref.pos_m, ((m[0][0], m[0][1]), (m[1][0], m[1][1]), (m[2][0], m[2][1]))


def estimate_row(meas) -> tuple[float, ...]:
    """A pose (Measurement, or None before alignment: NaN) as a record row of 9 floats."""
    if meas is None:
        return (math.nan,) * 9
    return (*meas.pos_w_m, *meas.vel_w_mps, *meas.euler_rad)


class VehicleRecorder:
    """``keep=False`` counts only (a fleet that stays up must not grow without bound);
    ``exchange_steps``, ``dt_us``: the lockstep exchange (K physics steps of ``dt_us``)."""

    def __init__(self, sysid: int, keep: bool = True, exchange_steps: int = 1, dt_us: int = 1000) -> None:
        self.sysid = sysid
        self.keep = keep
        self.exchange_steps = exchange_steps
        self.dt_us = dt_us
        self.ticks = 0
        self.time_us: list[int] = []
        self.outputs: list[VehicleControllerOutput] = []
        self.refs: list = []
        self.bus_published = 0
        self.bus_received = 0
        self.landed_us: int | None = None
        self.failsafe_log: list[tuple[int, str]] = []
        self.estimates: list[tuple[float, ...]] = []

    def add(self, time_us: int, out: VehicleControllerOutput, ref: MissionSample | None = None,
            flight=None, texts=(), estimate=None) -> None:
        """One exchange: the controller output, the reference it flew (None: idle), the failsafe
        ``texts`` ((severity, text)) of this exchange and, from ``flight`` (its FlightManager,
        after the failsafes), the plan at the later steps; ``estimate`` the raw feed's pose row
        (``estimate_row``; None on the state feed)."""
        self.ticks += 1
        if not self.keep:
            return
        if flight is not None and flight.landed and self.landed_us is None:
            self.landed_us = time_us
        self.failsafe_log.extend((time_us, text) for _, text in texts)
        self.time_us.append(time_us)
        self.outputs.append(out)
        self.refs.append(_row(ref))
        if estimate is not None:
            self.estimates.append(estimate)
        for j in range(1, self.exchange_steps):
            self.refs.append(_row(flight.planned_sample(time_us + j * self.dt_us) if flight is not None else None))

    def save(self, path: str, flight=None, failsafes=None) -> None:
        """The record; ``flight`` (FlightManager) and ``failsafes`` (Failsafes) give the outcome."""
        o = self.outputs
        K = self.exchange_steps
        X = len(o)
        tmp = f"{path}.tmp.npz"
        np.savez(tmp, sysid=self.sysid, exchange_steps=K, time_us=np.array(self.time_us, dtype=np.int64),
                 att_ref_rad=np.array([x.att_ref_rad for x in o]).reshape(-1, 3),
                 held_cmd=np.array([x.held_cmd for x in o]).reshape(-1, 3),
                 events=np.array([x.fired for x in o], dtype=bool).reshape(-1, 3),
                 barrier=np.array([x.barrier for x in o], dtype=bool).reshape(-1, 3),
                 ref_m=np.array([r[0] for r in self.refs], dtype=float).reshape(X, K, 3),
                 margins_m=np.array([r[1] for r in self.refs], dtype=float).reshape(X, K, 3, 2),
                 bus_published=self.bus_published, bus_received=self.bus_received,
                 **({} if not self.estimates else {"estimate": np.array(self.estimates, dtype=float).reshape(-1, 9)}),
                 **({} if flight is None else {
                     "landed": bool(flight.landed), "armed_at_end": bool(flight.armed),
                     "landed_us": -1 if self.landed_us is None else self.landed_us,
                     "final_mode": flight.mode.name, "reached": np.array(flight.reached, dtype=np.int64),
                     "failsafe_us": np.array([u for u, _ in self.failsafe_log], dtype=np.int64),
                     "failsafe_text": np.array([s for _, s in self.failsafe_log], dtype=str),
                     "fence_breaches": failsafes.breach_count if failsafes is not None else 0,
                     "envelope_breaches": failsafes.envelope_episodes if failsafes is not None else 0}))
        os.replace(tmp, path)
