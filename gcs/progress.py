"""``hexa-gcs wait``: follow the fleet until every vehicle's mission is complete (pure fold +
one-line progress text: ``FleetProgress.line``; mission time before the helix shows as the
countdown to it, ``mission_text``). Complete = MISSION_CURRENT.mission_state COMPLETE, which the vehicle
sends when its helix item is reached (autopilot/mission/flight_manager.py)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from contracts.ground.dialect import Message, mavlink2
from gcs.frames import Frame


_MISSION_CURRENT = mavlink2.MAVLINK_MSG_ID_MISSION_CURRENT
_NAMED_VALUES = frozenset({mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_INT})


def wants(frame: Frame) -> bool:
    """Whether ``FleetProgress.fold`` reads this frame's fields: MISSION_CURRENT, and NAMED_VALUE_*
    named T_MIS, EV_* or VIOL_*. Of any other frame it reads only the source and ``time_boot_ms``,
    so those may be folded undecoded (gcs/frames.py ``Frame``)."""
    if frame.msgid in _NAMED_VALUES:
        name = frame.chars("name")
        return name == b"T_MIS" or name.startswith((b"EV_", b"VIOL_"))
    return frame.msgid == _MISSION_CURRENT


@dataclass
class FleetProgress:
    sysids: list[int]

    def __post_init__(self) -> None:
        self.complete = {s: False for s in self.sysids}
        self.sim_s = {s: math.nan for s in self.sysids}
        self.mission_s = {s: math.nan for s in self.sysids}
        self.events = {s: 0 for s in self.sysids}
        self.violations = {s: 0 for s in self.sysids}
        self._parts: dict[tuple[int, str], dict[str, int]] = {}  # (sysid, prefix) -> latest value per name
        self.last_heard: dict[int, float] = {}  # wall time [s] of the last message per vehicle

    def fold(self, msg: Message, now_s: float = 0.0) -> None:
        s = msg.get_srcSystem()
        if s not in self.complete or msg.get_srcComponent() != 1:
            return
        self.last_heard[s] = now_s
        kind = msg.get_type()
        ms = getattr(msg, "time_boot_ms", None)
        if isinstance(ms, int):
            self.sim_s[s] = ms / 1000.0
        if kind == "MISSION_CURRENT" and getattr(msg, "mission_state", 0) == mavlink2.MISSION_STATE_COMPLETE:
            self.complete[s] = True
        elif kind in ("NAMED_VALUE_FLOAT", "NAMED_VALUE_INT"):
            raw = msg.chars("name") if isinstance(msg, Frame) else msg.name
            name = (raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)).split("\x00", 1)[0]
            if name == "T_MIS":
                v, last = float(msg.value), self.mission_s[s]
                if v != 0.0 or math.isnan(last) or last == 0.0:   # 0 after a mission time: the plan ended,
                    self.mission_s[s] = v                        # keep the last
            elif name.startswith("EV_"):
                self._acc(self.events, s, name, int(msg.value))
            elif name.startswith("VIOL_"):
                self._acc(self.violations, s, name, int(msg.value))

    def _acc(self, table: dict, s: int, name: str, v: int) -> None:
        parts = self._parts.setdefault((s, name.split("_", 1)[0]), {})
        parts[name] = v
        table[s] = sum(parts.values())

    def silent(self, now_s: float, after_s: float, since_s: float) -> list[int]:
        """Vehicles not heard for ``after_s`` (MAVSDK's 3 s connection rule); a vehicle never
        heard counts from ``since_s``, when the watching began."""
        return [s for s in self.sysids if now_s - self.last_heard.get(s, since_s) > after_s]

    @property
    def all_complete(self) -> bool:
        return all(self.complete.values())

    def line(self, wall_s: float, sim0: float | None) -> str:
        """One progress line: the least advanced vehicle's sim time and mission time (``mission_text``),
        the real-time factor, the fleet's events and violations, how many are complete."""
        sims = [v for v in self.sim_s.values() if not math.isnan(v)]
        mis = [v for v in self.mission_s.values() if not math.isnan(v)]
        sim = min(sims) if sims else math.nan
        rtf = (sim - sim0) / wall_s if sims and sim0 is not None and wall_s > 0 else math.nan
        done = sum(self.complete.values())
        return (f"sim {_num(sim, 7, 2)} s  {mission_text(min(mis) if mis else math.nan)}  "
                f"real-time x{_num(rtf, 4, 1)}  "
                f"events {sum(self.events.values()):6d}  violations {sum(self.violations.values())}  "
                f"complete {done}/{len(self.sysids)}")


def _num(v: float, width: int, digits: int) -> str:
    return "-".rjust(width) if math.isnan(v) else f"{v:{width}.{digits}f}"


def mission_text(mission_s: float) -> str:
    """Mission time (T_MIS: 0 at the helix start) in words: before the helix it counts down
    through take-off and the entry to the helix (``helix in 3.20 s``), then it is the time since
    the helix start (``helix start +12.34 s``: on the helix, then the way home and the landing);
    ``-`` before any T_MIS arrived."""
    if math.isnan(mission_s):
        return f"helix start {'-':>7} s"
    if mission_s < 0.0:
        return f"helix in {-mission_s:5.2f} s (take-off, entry)"
    return f"helix start {mission_s:+7.2f} s"
