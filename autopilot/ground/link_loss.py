"""Ground-station link loss, sans-I/O: GCS heartbeats in, lost / regained out.

Clock: the ground link's own wall clock (``time.monotonic``), not sim time. A ground station
sends its heartbeat at 1 Hz of *its* wall time whatever the simulation's speed, and a person
notices silence in wall time: measured on sim time, a fleet running 3x faster than real time
would declare a 1 s gap a 3 s one, and a paused lockstep would never declare a loss. PX4 SITL
in lockstep measures on its (simulated) clock because there the simulator paces to wall time.

Rules (PX4's COM_DL_LOSS_T): no loss before the first GCS heartbeat (MAV_TYPE_GCS) has been
heard; lost when none has arrived for ``timeout_s``; regained by the next one.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LinkLost:
    silent_s: float


@dataclass(frozen=True)
class LinkRegained:
    pass


class GcsLinkMonitor:
    def __init__(self) -> None:
        self.last_heard_s: float | None = None
        self.lost = False

    def heard(self, now_s: float) -> LinkRegained | None:
        """A GCS heartbeat arrived at ``now_s``."""
        self.last_heard_s = now_s
        if self.lost:
            self.lost = False
            return LinkRegained()
        return None

    def poll(self, now_s: float, timeout_s: float) -> LinkLost | None:
        """LinkLost once when the silence reaches ``timeout_s`` [s]."""
        if self.lost or self.last_heard_s is None or now_s - self.last_heard_s < timeout_s:
            return None
        self.lost = True
        return LinkLost(now_s - self.last_heard_s)
