"""Reproducible tlog stamps: fixed epoch + the vehicle's sim time (pure).

The vehicle stamps its telemetry with sim time since the simulator's start (GROUND_LINK.md:
``time_boot_ms`` [ms] / ``time_usec`` [us]). The logger stamps each record
``TLOG_EPOCH_US + latest sim time seen from that vehicle`` (the message's own time when it has
one), so two runs of the same scenario give the same stamps whatever the wall clock did.
Stamps are monotonic per file: a message whose sim time is older than one already seen keeps
the last stamp. Frames before the first timed message are stamped at the epoch.
"""
from __future__ import annotations

from gcs.tlog import TLOG_EPOCH_US

#: a ``time_usec`` above this is a Unix time, not sim time (about 1 year of sim time) [us]
_MAX_SIM_US = 365 * 24 * 3600 * 1_000_000


def sim_time_us(msg: object) -> int | None:
    """The sim time [us] a message carries in ``time_boot_ms`` or ``time_usec``; None if none."""
    ms = getattr(msg, "time_boot_ms", None)
    if isinstance(ms, int):
        return ms * 1000
    us = getattr(msg, "time_usec", None)
    if isinstance(us, int) and 0 <= us < _MAX_SIM_US:
        return us
    return None


class Stamper:
    """Stamps for one vehicle's file: epoch + latest sim time, never decreasing."""

    def __init__(self, epoch_us: int = TLOG_EPOCH_US) -> None:
        self.epoch_us = epoch_us
        self.sim_us = 0

    def stamp(self, msg: object | None) -> int:
        """The stamp [us since 1970] of the record holding ``msg`` (None: an unparsed frame)."""
        t = sim_time_us(msg) if msg is not None else None
        if t is not None and t > self.sim_us:
            self.sim_us = t
        return self.epoch_us + self.sim_us
