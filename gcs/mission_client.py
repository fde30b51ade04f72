"""Ground-station side of the MAVLink mission protocol (upload, download, clear), sans-I/O.

Design rules (after h11):
1. One transfer at a time; the states and every (state, message) pair the client reacts to are
   in ``_TRANSITIONS``; other messages are ignored.
2. Time is an argument (``now_s``: link wall time [s]). The client re-sends the message it sent
   last after ITEM_TIMEOUT_S without a useful answer, at most MAX_RETRIES times, then fails with
   a timeout that names what it awaited. Any progress resets the retry count.
3. A transfer ends exactly once, in ``result``: success (download: the items), or failure with
   the vehicle's MISSION_ACK code name and the STATUSTEXT reason the vehicle sent before it.
4. Only messages from the target vehicle (system, component) addressed to us are used.
"""
from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

from contracts.ground.dialect import Message, mavlink2
from contracts.ground.mission_items import Item, readdress
from contracts.ground.mission_transfer import ITEM_TIMEOUT_S, MAX_RETRIES, MISSION
from contracts.ground.step import EMPTY, Step

#: GCS identity (QGroundControl's system 255, component MAV_COMP_ID_MISSIONPLANNER 190).
GCS_SYSID = 255
GCS_COMPID = mavlink2.MAV_COMP_ID_MISSIONPLANNER


class ClientState(enum.Enum):
    IDLE = "idle"
    UPLOADING = "uploading"          # COUNT sent; answering requests until the ACK
    LISTING = "listing"              # REQUEST_LIST sent; awaiting COUNT
    DOWNLOADING = "downloading"      # REQUEST_INT(k) sent; awaiting item k
    CLEARING = "clearing"            # CLEAR_ALL sent; awaiting ACK


@dataclass(frozen=True)
class TransferResult:
    """How a transfer ended. ``result_name``: the vehicle's MAV_MISSION_RESULT name, or
    "TIMEOUT"; ``items``: the downloaded plan (empty otherwise)."""

    operation: str
    mission_type: int
    ok: bool
    result_name: str
    reason: str = ""
    items: tuple[Item, ...] = ()


_TRANSITIONS: dict[tuple[ClientState, str], str] = {
    (ClientState.UPLOADING, "MISSION_REQUEST_INT"): "_send_item",
    (ClientState.UPLOADING, "MISSION_REQUEST"): "_send_item",
    (ClientState.UPLOADING, "MISSION_ACK"): "_ack_end",
    (ClientState.LISTING, "MISSION_COUNT"): "_got_count",
    (ClientState.LISTING, "MISSION_ACK"): "_ack_end",
    (ClientState.DOWNLOADING, "MISSION_ITEM_INT"): "_got_item",
    (ClientState.DOWNLOADING, "MISSION_ACK"): "_ack_end",
    (ClientState.CLEARING, "MISSION_ACK"): "_ack_end",
    (ClientState.UPLOADING, "STATUSTEXT"): "_statustext",
    (ClientState.LISTING, "STATUSTEXT"): "_statustext",
    (ClientState.DOWNLOADING, "STATUSTEXT"): "_statustext",
    (ClientState.CLEARING, "STATUSTEXT"): "_statustext",
}
#: the message kinds ``handle`` reads (it ignores every other kind)
READS = frozenset(kind for _, kind in _TRANSITIONS)


class MissionClient:
    """Drives one vehicle's mission protocol from the ground station."""

    def __init__(self, target_sysid: int, target_compid: int = 1,
                 sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.target = (target_sysid, target_compid)
        self.sysid, self.compid = sysid, compid
        self.state = ClientState.IDLE
        self.result: TransferResult | None = None
        self._op = ""
        self._type = MISSION
        self._items: list[Item] = []
        self._count = 0
        self._last_sent: Message | None = None
        self._awaiting = ""
        self._deadline_s = 0.0
        self._retries = 0
        self._reason = ""

    # ------------------------------------------------------------------ start a transfer

    def start_upload(self, items: Sequence[Item], now_s: float, mission_type: int = MISSION) -> Step:
        """Upload ``items`` (seq 0..n-1); an empty list clears like the standard says."""
        self._begin("upload", mission_type, ClientState.UPLOADING)
        self._items = [readdress(it, *self.target, seq=k, mission_type=mission_type) for k, it in enumerate(items)]
        self._count = len(self._items)
        msg = mavlink2.MAVLink_mission_count_message(*self.target, self._count, mission_type)
        return self._send(msg, "MISSION_REQUEST_INT 0" if self._count else "MISSION_ACK", now_s)

    def start_download(self, now_s: float, mission_type: int = MISSION) -> Step:
        self._begin("download", mission_type, ClientState.LISTING)
        msg = mavlink2.MAVLink_mission_request_list_message(*self.target, mission_type)
        return self._send(msg, "MISSION_COUNT", now_s)

    def start_clear(self, now_s: float, mission_type: int = mavlink2.MAV_MISSION_TYPE_ALL) -> Step:
        self._begin("clear", mission_type, ClientState.CLEARING)
        msg = mavlink2.MAVLink_mission_clear_all_message(*self.target, mission_type)
        return self._send(msg, "MISSION_ACK", now_s)

    # ------------------------------------------------------------------ inputs

    def handle(self, msg: Message, now_s: float) -> Step:
        handler = _TRANSITIONS.get((self.state, msg.get_type()))
        if handler is None or (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
            return EMPTY
        if getattr(msg, "target_system", self.sysid) not in (0, self.sysid) or \
                getattr(msg, "target_component", self.compid) not in (0, self.compid):
            return EMPTY
        if msg.get_type() != "STATUSTEXT" and getattr(msg, "mission_type", self._type) != self._type:
            return EMPTY
        return getattr(self, handler)(msg, now_s)

    def tick(self, now_s: float) -> Step:
        """Re-send the last message after ITEM_TIMEOUT_S; fail after MAX_RETRIES re-sends."""
        if self.state is ClientState.IDLE or self._last_sent is None or now_s < self._deadline_s:
            return EMPTY
        if self._retries >= MAX_RETRIES:
            return self._end(False, "TIMEOUT", f"timeout awaiting {self._awaiting}")
        self._retries += 1
        self._deadline_s = now_s + ITEM_TIMEOUT_S
        return Step((self._last_sent,))

    # ------------------------------------------------------------------ helpers

    def _begin(self, op: str, mission_type: int, state: ClientState) -> None:
        if self.state is not ClientState.IDLE:
            raise RuntimeError(f"mission client busy with a {self._op}")
        self._op, self._type, self.state = op, mission_type, state
        self.result, self._reason, self._items, self._retries = None, "", [], 0

    def _send(self, msg: Message, awaiting: str, now_s: float, progress: bool = True) -> Step:
        self._last_sent, self._awaiting = msg, awaiting
        self._deadline_s = now_s + ITEM_TIMEOUT_S
        if progress:
            self._retries = 0
        return Step((msg,))

    def _end(self, ok: bool, result_name: str, reason: str = "", items: tuple[Item, ...] = ()) -> Step:
        self.result = TransferResult(self._op, self._type, ok, result_name, reason, items)
        self.state, self._last_sent = ClientState.IDLE, None
        return Step(events=(self.result,))

    # ------------------------------------------------------------------ transitions

    def _send_item(self, msg: Message, now_s: float) -> Step:
        if not 0 <= msg.seq < self._count:
            return EMPTY
        last = msg.seq == self._count - 1
        awaiting = "MISSION_ACK" if last else f"MISSION_REQUEST_INT {msg.seq + 1}"
        return self._send(self._items[msg.seq], awaiting, now_s)

    def _ack_end(self, msg: Message, now_s: float) -> Step:
        name = mavlink2.enums["MAV_MISSION_RESULT"][msg.type].name if msg.type in \
            mavlink2.enums["MAV_MISSION_RESULT"] else f"MAV_MISSION_RESULT {msg.type}"
        if self.state is ClientState.UPLOADING and msg.type == mavlink2.MAV_MISSION_ACCEPTED \
                and self._awaiting != "MISSION_ACK":
            return EMPTY      # an ACCEPTED before every item was asked for is not ours (stale)
        return self._end(msg.type == mavlink2.MAV_MISSION_ACCEPTED, name, self._reason)

    def _got_count(self, msg: Message, now_s: float) -> Step:
        self._count, self._items = msg.count, []
        if msg.count == 0:
            return self._finish_download()
        return self._request_next(now_s)

    def _request_next(self, now_s: float) -> Step:
        k = len(self._items)
        self.state = ClientState.DOWNLOADING
        req = mavlink2.MAVLink_mission_request_int_message(*self.target, k, self._type)
        return self._send(req, f"MISSION_ITEM_INT {k}", now_s)

    def _got_item(self, msg: Message, now_s: float) -> Step:
        if msg.seq != len(self._items):
            return EMPTY      # duplicate or stale: the pending request is re-sent by tick
        self._items.append(readdress(msg, 0, 0))
        if len(self._items) < self._count:
            return self._request_next(now_s)
        return self._finish_download()

    def _finish_download(self) -> Step:
        ack = mavlink2.MAVLink_mission_ack_message(*self.target, mavlink2.MAV_MISSION_ACCEPTED, self._type)
        return Step((ack,)) + self._end(True, "MAV_MISSION_ACCEPTED", "", tuple(self._items))

    def _statustext(self, msg: Message, now_s: float) -> Step:
        text = msg.text.decode("ascii", "replace") if isinstance(msg.text, bytes) else str(msg.text)
        self._reason = (self._reason + text) if msg.chunk_seq else text
        return EMPTY
