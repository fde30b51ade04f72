"""Ground-station side of COMMAND_LONG -> COMMAND_ACK, sans-I/O (docs/protocols.md §4).

Design rules (as gcs/mission_client.py):
1. One command in flight per client; ``handle(msg, now_s)`` and ``tick(now_s)`` return a Step.
2. MAVSDK-like retries: no ACK within COMMAND_TIMEOUT_S re-sends the command with
   ``confirmation`` + 1 (the vehicle answers a retry again without re-running it), at most
   MAX_RETRIES times, then the command fails with "TIMEOUT".
3. MAV_RESULT_IN_PROGRESS (5) is not the end: it restarts the wait for the final ACK.
4. A STATUSTEXT from the vehicle while the command is in flight is kept as the reason (the
   vehicle sends it just before a rejecting ACK).
Unused params are NaN, as MAVSDK sends them.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from contracts.ground.dialect import Message, mavlink2
from contracts.ground.step import EMPTY, Step
from gcs.mission_client import GCS_COMPID, GCS_SYSID

#: wait for a COMMAND_ACK before re-sending [s] (MAVSDK's default 0.5 s)
COMMAND_TIMEOUT_S = 0.5
#: re-sends before the command times out (MAVSDK: 5 retries)
MAX_RETRIES = 5


@dataclass(frozen=True)
class CommandResult:
    """``result_name``: the MAV_RESULT name of the final ACK, or "TIMEOUT"."""

    command: int
    ok: bool
    result_name: str
    reason: str = ""


def statustext_of(msg: Message) -> str:
    """STATUSTEXT.text as str, NUL padding removed."""
    raw = msg.text
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]


def result_name(result: int) -> str:
    e = mavlink2.enums["MAV_RESULT"].get(result)
    return e.name if e is not None else f"MAV_RESULT {result}"


class CommandClient:
    """Sends one COMMAND_LONG at a time to ``target`` and waits for its COMMAND_ACK."""

    def __init__(self, target_sysid: int, target_compid: int = 1,
                 sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.target = (target_sysid, target_compid)
        self.sysid, self.compid = sysid, compid
        self.result: CommandResult | None = None
        self._command: int | None = None
        self._params: tuple[float, ...] = ()
        self._confirmation = 0
        self._deadline_s = 0.0
        self._reason = ""

    @property
    def busy(self) -> bool:
        return self._command is not None

    def start(self, command: int, params: Sequence[float], now_s: float) -> Step:
        """Send ``command`` with up to 7 params (missing ones NaN)."""
        if self.busy:
            raise RuntimeError(f"command client busy with command {self._command}")
        p = tuple(float(v) for v in params) + (math.nan,) * (7 - len(params))
        self._command, self._params, self._confirmation = command, p[:7], 0
        self.result, self._reason = None, ""
        return self._send(now_s)

    def _send(self, now_s: float) -> Step:
        assert self._command is not None
        self._deadline_s = now_s + COMMAND_TIMEOUT_S
        msg = mavlink2.MAVLink_command_long_message(*self.target, self._command, self._confirmation, *self._params)
        return Step((msg,))

    def handle(self, msg: Message, now_s: float) -> Step:
        if not self.busy or (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
            return EMPTY
        kind = msg.get_type()
        if kind == "STATUSTEXT":
            text = statustext_of(msg)
            self._reason = (self._reason + text) if msg.chunk_seq else text
            return EMPTY
        if kind != "COMMAND_ACK" or msg.command != self._command:
            return EMPTY
        if getattr(msg, "target_system", 0) not in (0, self.sysid) or \
                getattr(msg, "target_component", 0) not in (0, self.compid):
            return EMPTY
        if msg.result == mavlink2.MAV_RESULT_IN_PROGRESS:
            self._deadline_s = now_s + COMMAND_TIMEOUT_S
            return EMPTY
        ok = msg.result == mavlink2.MAV_RESULT_ACCEPTED
        return self._end(ok, result_name(msg.result), "" if ok else self._reason)

    def tick(self, now_s: float) -> Step:
        if not self.busy or now_s < self._deadline_s:
            return EMPTY
        if self._confirmation >= MAX_RETRIES:
            return self._end(False, "TIMEOUT", f"no COMMAND_ACK for command {self._command} "
                                               f"after {MAX_RETRIES} retries")
        self._confirmation += 1
        return self._send(now_s)

    def _end(self, ok: bool, name: str, reason: str) -> Step:
        assert self._command is not None
        self.result = CommandResult(self._command, ok, name, reason)
        self._command = None
        return Step(events=(self.result,))
