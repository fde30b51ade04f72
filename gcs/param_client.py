"""Ground-station side of the MAVLink parameter protocol, sans-I/O (docs/protocols.md §6).

Design rules (as gcs/mission_client.py):
1. One operation at a time: ``start_list``, ``start_get(name)`` or ``start_set(name, value)``;
   ``handle`` / ``tick`` return Steps; the operation ends once, in ``result``.
2. Retries: no useful answer within PARAM_TIMEOUT_S re-sends (list: PARAM_REQUEST_READ by index
   for every missing index), at most MAX_RETRIES times without progress, then "TIMEOUT".
3. A set succeeds when the vehicle's PARAM_VALUE for that name holds the requested value
   (as float32, the wire type); another value means the vehicle kept the old one: "REJECTED"
   with the STATUSTEXT reason it sent. A set or get answered by a STATUSTEXT only (unknown
   name) ends "REJECTED" at the timeout, with that reason.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contracts.ground.dialect import Message, mavlink2
from contracts.ground.param_wire import REAL32, param_name
from contracts.ground.step import EMPTY, Step
from gcs.command_client import statustext_of
from gcs.mission_client import GCS_COMPID, GCS_SYSID

#: wait for PARAM_VALUE before re-sending [s]
PARAM_TIMEOUT_S = 0.5
MAX_RETRIES = 5


@dataclass(frozen=True)
class ParamResult:
    """``values``: name -> value (list: the whole table in index order; get/set: one entry)."""

    operation: str
    ok: bool
    result_name: str              # "OK", "REJECTED" or "TIMEOUT"
    reason: str = ""
    values: tuple[tuple[str, float], ...] = ()


class ParamClient:
    def __init__(self, target_sysid: int, target_compid: int = 1,
                 sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.target = (target_sysid, target_compid)
        self.sysid, self.compid = sysid, compid
        self.result: ParamResult | None = None
        self._op = ""
        self._name = ""
        self._value = 0.0
        self._count: int | None = None
        self._got: dict[int, tuple[str, float]] = {}
        self._retries = 0
        self._deadline_s = 0.0
        self._reason = ""

    @property
    def busy(self) -> bool:
        return self._op != ""

    # ------------------------------------------------------------------ start

    def start_list(self, now_s: float) -> Step:
        self._begin("list", "")
        return self._send((mavlink2.MAVLink_param_request_list_message(*self.target),), now_s)

    def start_get(self, name: str, now_s: float) -> Step:
        self._begin("get", name)
        return self._send((self._read(name),), now_s)

    def start_set(self, name: str, value: float, now_s: float) -> Step:
        self._begin("set", name)
        self._value = float(np.float32(value))
        return self._send((self._set_msg(),), now_s)

    def _begin(self, op: str, name: str) -> None:
        if self.busy:
            raise RuntimeError(f"param client busy with a {self._op}")
        if len(name.encode("ascii", "replace")) > 16:
            raise ValueError(f"parameter name {name!r} longer than 16 characters")
        self._op, self._name, self._count, self._got = op, name, None, {}
        self.result, self._reason, self._retries = None, "", 0

    def _read(self, name: str = "", index: int = -1) -> Message:
        return mavlink2.MAVLink_param_request_read_message(*self.target, name.encode("ascii"), index)

    def _set_msg(self) -> Message:
        return mavlink2.MAVLink_param_set_message(*self.target, self._name.encode("ascii"), self._value, REAL32)

    def _send(self, msgs: tuple[Message, ...], now_s: float) -> Step:
        self._deadline_s = now_s + PARAM_TIMEOUT_S
        return Step(msgs)

    # ------------------------------------------------------------------ inputs

    def handle(self, msg: Message, now_s: float) -> Step:
        if not self.busy or (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
            return EMPTY
        kind = msg.get_type()
        if kind == "STATUSTEXT":
            text = statustext_of(msg)
            self._reason = (self._reason + text) if msg.chunk_seq else text
            return EMPTY
        if kind != "PARAM_VALUE":
            return EMPTY
        name = param_name(msg.param_id)
        if self._op == "list":
            return self._listed(msg, name, now_s)
        if name != self._name:
            return EMPTY
        value = float(msg.param_value)
        if self._op == "get" or value == self._value:
            return self._end(True, "OK", "", ((name, value),))
        return self._end(False, "REJECTED", self._reason or f"vehicle kept {name} = {value:g}", ((name, value),))

    def _listed(self, msg: Message, name: str, now_s: float) -> Step:
        if self._count is None:
            self._count = msg.param_count
        if 0 <= msg.param_index < self._count and msg.param_index not in self._got:
            self._got[msg.param_index] = (name, float(msg.param_value))
            self._retries = 0
            self._deadline_s = now_s + PARAM_TIMEOUT_S
        if len(self._got) == self._count:
            return self._end(True, "OK", "", tuple(self._got[k] for k in range(self._count)))
        return EMPTY

    def tick(self, now_s: float) -> Step:
        if not self.busy or now_s < self._deadline_s:
            return EMPTY
        if self._retries >= MAX_RETRIES:
            if self._reason and self._op != "list":
                return self._end(False, "REJECTED", self._reason)
            what = f"'{self._name}'" if self._name else "the parameter list"
            return self._end(False, "TIMEOUT", f"no PARAM_VALUE for {what} after {MAX_RETRIES} retries")
        self._retries += 1
        if self._op == "list":
            if self._count is None:
                return self._send((mavlink2.MAVLink_param_request_list_message(*self.target),), now_s)
            missing = [k for k in range(self._count) if k not in self._got]
            return self._send(tuple(self._read(index=k) for k in missing), now_s)
        if self._op == "get":
            return self._send((self._read(self._name),), now_s)
        return self._send((self._set_msg(),), now_s)

    def _end(self, ok: bool, name: str, reason: str, values: tuple[tuple[str, float], ...] = ()) -> Step:
        self.result = ParamResult(self._op, ok, name, reason, values)
        self._op = ""
        return Step(events=(self.result,))
