"""Vehicle side of the MAVLink parameter protocol, sans-I/O (docs/protocols.md §6).

Design rules: stateless between messages (the table is the state); every reaction in
``_TRANSITIONS``; all values REAL32 (MAVSDK decodes INT types bytewise for non-ArduPilot
autopilots). PARAM_REQUEST_LIST returns the whole list in one Step, in index order; pacing it on
the wire is the shell's job. A rejected PARAM_SET (unknown, non-finite, out of bounds, or refused
by the setter) keeps the old value: the current PARAM_VALUE (when the name exists) and a
STATUSTEXT reason go out.

Table interface (adapt to autopilot/params/vehicle_params.py later): ``entries()`` -> sequence of
``ParamEntry`` in index order, and ``setter(name, value) -> reason | None``.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from contracts.ground.dialect import AUTOPILOT_COMPID, Message, addressed_to, mavlink2
from contracts.ground.param_wire import PARAM_ID_CHARS, REAL32, param_name
from contracts.ground.step import EMPTY, Step, statustext



@dataclass(frozen=True)
class ParamEntry:
    """One parameter: name (<= 16 ASCII chars), value and inclusive bounds (in its unit)."""

    name: str
    value: float
    min: float
    max: float


Setter = Callable[[str, float], "str | None"]


_TRANSITIONS = {"PARAM_REQUEST_LIST": "_list", "PARAM_REQUEST_READ": "_read", "PARAM_SET": "_set"}


class ParamServer:
    def __init__(self, sysid: int, entries: Callable[[], Sequence[ParamEntry]], setter: Setter,
                 compid: int = AUTOPILOT_COMPID) -> None:
        self.sysid, self.compid = sysid, compid
        self._entries, self._setter = entries, setter
        for e in entries():
            if len(e.name.encode("ascii")) > PARAM_ID_CHARS:
                raise ValueError(f"parameter name {e.name!r} longer than {PARAM_ID_CHARS} characters")

    def handle(self, msg: Message, now_s: float) -> Step:
        """React to one message; ``now_s`` [s] is unused (no timers) but kept for uniformity."""
        h = _TRANSITIONS.get(msg.get_type())
        if h is None or not addressed_to(msg, self.sysid, self.compid):
            return EMPTY
        return getattr(self, h)(msg)

    def _value(self, table: Sequence[ParamEntry], k: int) -> Message:
        e = table[k]
        return mavlink2.MAVLink_param_value_message(e.name.encode("ascii"), e.value, REAL32, len(table), k)

    def _list(self, msg: Message) -> Step:
        table = list(self._entries())
        return Step(tuple(self._value(table, k) for k in range(len(table))))

    def _index(self, table: Sequence[ParamEntry], name: str) -> int | None:
        return next((k for k, e in enumerate(table) if e.name == name), None)

    def _read(self, msg: Message) -> Step:
        table = list(self._entries())
        if msg.param_index >= 0:
            k = msg.param_index if msg.param_index < len(table) else None
            what = f"index {msg.param_index}"
        else:
            k = self._index(table, param_name(msg.param_id))
            what = f"'{param_name(msg.param_id)}'"
        if k is None:
            return Step(statustext(f"param read: no parameter {what}", mavlink2.MAV_SEVERITY_WARNING))
        return Step((self._value(table, k),))

    def _set(self, msg: Message) -> Step:
        table = list(self._entries())
        name, value = param_name(msg.param_id), float(msg.param_value)
        k = self._index(table, name)
        if k is None:
            return Step(statustext(f"param set: unknown parameter '{name}'"))
        e = table[k]
        if not math.isfinite(value):
            reason = f"param set {name}: value {value} is not finite"
        elif not e.min <= value <= e.max:
            reason = f"param set {name}: {value:g} outside [{e.min:g}, {e.max:g}]"
        else:
            refused = self._setter(name, value)
            reason = None if refused is None else f"param set {name}: {refused}"
        table = list(self._entries())      # re-read: the answer is what the table now holds
        k = self._index(table, name)
        assert k is not None
        return Step((statustext(reason) if reason else ()) + (self._value(table, k),))
