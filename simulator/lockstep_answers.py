"""Classification of one vehicle's HIL_ACTUATOR_CONTROLS answers against the lockstep tick
(pure, no I/O). The server feeds every decoded answer here and acts on the verdict.

Rules (contracts/LOCKSTEP.md, "Missing, duplicated, stale and late frames"):
  * ACCEPT     time_usec == t_k, lockstep flag set, controls finite, first answer to t_k.
  * ECHO       an extra answer to t_0 while fewer answers to t_0 have arrived than t_0 states
               were sent (the free-wheel resends each draw one answer): expected, counted.
  * DUPLICATE  a second answer to a tick already answered (reported, ignored).
  * STALE      an answer to a tick older than the last answered one (reported, ignored).
  * FUTURE     time_usec > t_k: the vehicle cannot have seen that state (fault).
  * NO_LOCKSTEP the lockstep flag (bit 0 of flags) is clear (fault).
  * NON_FINITE a NaN or infinite control (fault: never integrated).
A fault is handled by the server's vehicle-fault policy (exit or drop).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from contracts.lockstep_codec import ActuatorAnswer


class Verdict(Enum):
    ACCEPT = "accept"
    ECHO = "free-wheel echo"
    DUPLICATE = "duplicated answer"
    STALE = "stale answer"
    FUTURE = "answer from the future"
    NO_LOCKSTEP = "answer without the lockstep flag"
    NON_FINITE = "non-finite controls"

    @property
    def is_fault(self) -> bool:
        return self in (Verdict.FUTURE, Verdict.NO_LOCKSTEP, Verdict.NON_FINITE)


@dataclass
class AnswerTracker:
    """Per-vehicle lockstep bookkeeping (mutable, owned by the server's loop).

    t0_us:            first tick's time [us]
    last_answered_us: time of the last accepted answer [us] (None before the first)
    t0_sent:          how many tick-0 states were sent (1 + free-wheel resends)
    t0_answers:       how many answers to t_0 arrived
    """

    t0_us: int
    last_answered_us: int | None = None
    t0_sent: int = 0
    t0_answers: int = 0

    @property
    def answered_once(self) -> bool:
        return self.last_answered_us is not None

    def classify(self, answer: ActuatorAnswer, tick_us: int) -> Verdict:
        """Verdict on ``answer`` while the fleet waits on (or has passed) tick ``tick_us``."""
        t = answer.time_us
        if t > tick_us:
            return Verdict.FUTURE
        if t == self.t0_us:
            self.t0_answers += 1
            if self.t0_answers > 1 and self.t0_answers <= self.t0_sent:
                return Verdict.ECHO
        if not answer.lockstep:
            return Verdict.NO_LOCKSTEP
        # the controls are float32 values: six of them cannot sum past float64's range, so the
        # sum is finite exactly when every control is
        if not math.isfinite(sum(answer.controls)):
            return Verdict.NON_FINITE
        if self.last_answered_us is not None:
            if t == self.last_answered_us:
                return Verdict.DUPLICATE
            if t < self.last_answered_us:
                return Verdict.STALE
        if t < tick_us:
            return Verdict.STALE  # older than the current tick but never answered: skipped
        self.last_answered_us = t
        return Verdict.ACCEPT
