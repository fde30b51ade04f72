"""The autopilot's per-tick run record (the controller side of a SITL report), written as .npz.

Arrays (T ticks): time_us (T,), att_ref_rad (T, 3) = y_{i,0}, held_cmd (T, 3) = theta_{i,q},
events (T, 3) bool, barrier (T, 3) bool; scalars: sysid, bus_published, bus_received
(neighbour messages that entered the computation, the in-process runner's definition).
"""
from __future__ import annotations

import os

import numpy as np

from autopilot.core.vehicle_controller import VehicleControllerOutput


class VehicleRecorder:
    """``keep=False`` counts only (a fleet that stays up must not grow without bound)."""

    def __init__(self, sysid: int, keep: bool = True) -> None:
        self.sysid = sysid
        self.keep = keep
        self.ticks = 0
        self.time_us: list[int] = []
        self.outputs: list[VehicleControllerOutput] = []
        self.bus_published = 0
        self.bus_received = 0

    def add(self, time_us: int, out: VehicleControllerOutput) -> None:
        self.ticks += 1
        if self.keep:
            self.time_us.append(time_us)
            self.outputs.append(out)

    def save(self, path: str) -> None:
        o = self.outputs
        tmp = f"{path}.tmp.npz"
        np.savez(tmp, sysid=self.sysid, time_us=np.array(self.time_us, dtype=np.int64),
                 att_ref_rad=np.array([x.att_ref_rad for x in o]).reshape(-1, 3),
                 held_cmd=np.array([x.held_cmd for x in o]).reshape(-1, 3),
                 events=np.array([x.fired for x in o], dtype=bool).reshape(-1, 3),
                 barrier=np.array([x.barrier for x in o], dtype=bool).reshape(-1, 3),
                 bus_published=self.bus_published, bus_received=self.bus_received)
        os.replace(tmp, path)
