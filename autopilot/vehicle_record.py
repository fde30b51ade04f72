"""The autopilot's run record (the controller side of a SITL report), written as .npz.

Per exchange (X exchanges): time_us (X,), att_ref_rad (X, 3) = y_{i,0}, held_cmd (X, 3) =
theta_{i,q}, events (X, 3) bool, barrier (X, 3) bool. Per physics step of each exchange (K steps,
the exchange's own first): what the vehicle flew — ref_m (X, K, 3) its reference without the
offset [m] and margins_m (X, K, 3, 2) its envelope margins (k_a, k_b) per axis [m], NaN while
idle; the steps after the first are the
plan in force sampled without acting on it (``FlightManager.planned_sample``), as the in-process
runner records them. Scalars: sysid, exchange_steps, bus_published, bus_received (neighbour
messages that entered the computation, the in-process runner's definition).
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

    def add(self, time_us: int, out: VehicleControllerOutput, ref: MissionSample | None = None,
            flight=None) -> None:
        """One exchange: the controller output, the reference it flew (None: idle) and, from
        ``flight`` (its FlightManager, after the failsafes), the plan at the later steps."""
        self.ticks += 1
        if not self.keep:
            return
        self.time_us.append(time_us)
        self.outputs.append(out)
        self.refs.append(_row(ref))
        for j in range(1, self.exchange_steps):
            self.refs.append(_row(flight.planned_sample(time_us + j * self.dt_us) if flight is not None else None))

    def save(self, path: str) -> None:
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
                 bus_published=self.bus_published, bus_received=self.bus_received)
        os.replace(tmp, path)
