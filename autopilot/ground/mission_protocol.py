"""Vehicle side of the MAVLink mission protocol, sans-I/O (docs/protocols.md §5).

Design rules (after h11's state module):
1. One upload at a time, in one of two states: IDLE or RECEIVING. Every (state, message) pair
   the machine reacts to is in ``_TRANSITIONS``; anything else is ignored without output.
2. Time is an argument: ``handle(msg, now_s)`` and ``tick(now_s)``, ``now_s`` = wall time of
   the link [s]. Retries happen only in ``tick``.
3. Uploads are atomic: items are collected aside, each checked as it arrives (``ITEM_CHECKS``:
   a bad item ends the upload with its MISSION_ACK code at once, as PX4 does), the whole plan goes
   to the validator, and only an accepted plan replaces the stored one. An error, a cancel or a
   timeout keeps the old plan.
4. Downloads need no state of their own: REQUEST_LIST snapshots the plan for that requester
   (so a concurrent upload cannot mix two plans into one download); requests are answered from
   the snapshot or, without one, from the stored plan. MAVProxy never sends the final ACK, so a
   snapshot also ends after TRANSFER_TIMEOUT_S without requests.
5. Replies are addressed to the requester's system/component; targets 0 or our ids accepted.
6. Uploads ask with MISSION_REQUEST_INT; a re-request after a timeout switches between it and
   the legacy MISSION_REQUEST (MAVProxy 1.8 answers only the legacy one), and the kind that got
   an answer stays. A legacy MISSION_ITEM is stored as the MISSION_ITEM_INT it stands for (global
   frames: lat/lon * 1e7 from its float32 degrees; local: metres * 1e4).

Plans are stored per mission_type: MISSION (0), FENCE (1) and RALLY (2); CLEAR_ALL with ALL
(255) clears all three. pymavlink 2.4.50's MISSION_COUNT/ACK have no opaque_id,
so none is sent.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from contracts.ground.dialect import AUTOPILOT_COMPID, Message, addressed_to, mavlink2, source
from contracts.ground.mission_items import (HEXAFLEET_COMMANDS, Item, PlanError, check_nav_item, check_position,
                                           decode_plan, readdress)
from contracts.ground.mission_transfer import (ALL, FENCE, ITEM_TIMEOUT_S, MAX_RETRIES, MISSION, RALLY,
                                              TRANSFER_TIMEOUT_S)
from contracts.ground.step import EMPTY, Step, statustext

#: largest plan accepted per mission_type; more answers NO_SPACE.
MAX_ITEMS = 1000

STORED_TYPES = (MISSION, FENCE, RALLY)

Validator = Callable[[tuple[Item, ...]], object]
"""Checks a complete plan; returns its decoded form or raises PlanError."""


def validate_mission(items: tuple[Item, ...]) -> object:
    """Default MISSION validator: ``decode_plan`` -> (Mission | None, nav items)."""
    return decode_plan(items, MISSION)


FENCE_COMMANDS = frozenset(range(mavlink2.MAV_CMD_NAV_FENCE_RETURN_POINT, mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION + 1))


def validate_fence(items: tuple[Item, ...]) -> object:
    """Default FENCE validator: MAV_CMD_NAV_FENCE_* (5000..5004) items, stored verbatim."""
    for k, it in enumerate(items):
        if it.seq != k:
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq, f"item at position {k} has seq {it.seq}")
        check_fence_item(it)
    return tuple(items)


def validate_rally(items: tuple[Item, ...]) -> object:
    """Default RALLY validator: MAV_CMD_NAV_RALLY_POINT (5100) items at a position the vehicle
    can fly to (``check_position``), stored verbatim."""
    for k, it in enumerate(items):
        if it.seq != k:
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq, f"item at position {k} has seq {it.seq}")
        check_rally_item(it)
    return tuple(items)


def check_mission_item(it: Item) -> None:
    """One MISSION item on arrival: a supported command, an ordinary one within its rules
    (``check_nav_item``); the hexafleet block is judged whole, when the transfer completes."""
    if it.command not in HEXAFLEET_COMMANDS:
        check_nav_item(it)


def check_fence_item(it: Item) -> None:
    if it.command not in FENCE_COMMANDS:
        raise PlanError(mavlink2.MAV_MISSION_UNSUPPORTED, it.seq, f"command {it.command} is not a fence item")


def check_rally_item(it: Item) -> None:
    if it.command != mavlink2.MAV_CMD_NAV_RALLY_POINT:
        raise PlanError(mavlink2.MAV_MISSION_UNSUPPORTED, it.seq, f"command {it.command} is not a rally point")
    check_position(it)


#: the check of each item as it arrives, per mission_type (a failing item ends the upload at once)
ITEM_CHECKS: dict[int, Callable[[Item], None]] = {MISSION: check_mission_item, FENCE: check_fence_item,
                                                   RALLY: check_rally_item}


GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})   # lat/lon frames (common.xml MAV_FRAME)
LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 12, 13, 14, 15, 16, 20, 21, 22, 23})


def int_item(m: Message) -> Item:
    """The MISSION_ITEM_INT a legacy MISSION_ITEM stands for (x, y: lat/lon * 1e7 in global
    frames, metres * 1e4 in local ones, as they are otherwise)."""
    scale = 1e7 if m.frame in GLOBAL_FRAMES else 1e4 if m.frame in LOCAL_FRAMES else 1.0
    x, y = (round(v * scale) if math.isfinite(v) else 0 for v in (m.x, m.y))
    lim = 2 ** 31 - 1
    x, y = max(-lim, min(lim, x)), max(-lim, min(lim, y))
    it = mavlink2.MAVLink_mission_item_int_message(m.target_system, m.target_component, m.seq, m.frame, m.command,
                                                    m.current, m.autocontinue, m.param1, m.param2, m.param3,
                                                    m.param4, x, y, m.z, m.mission_type)
    it._header = m._header        # keep the sender: replies and the partner check use it
    return it


# ----------------------------------------------------------------------------- events

@dataclass(frozen=True)
class PlanAccepted:
    """A complete, validated plan replaced the stored one."""

    mission_type: int
    items: tuple[Item, ...]
    decoded: object


@dataclass(frozen=True)
class PlanCleared:
    mission_type: int


@dataclass(frozen=True)
class UploadFailed:
    """The upload ended without replacing the plan; ``result`` is the MAV_MISSION_RESULT sent."""

    mission_type: int
    result: int
    reason: str


@dataclass(frozen=True)
class CurrentChanged:
    seq: int


class UploadState(enum.Enum):
    IDLE = "idle"
    RECEIVING = "receiving"


@dataclass
class _Upload:
    partner: tuple[int, int]
    mission_type: int
    count: int
    items: list[Item]
    deadline_s: float
    retries: int = 0
    legacy: bool = False           # ask with MISSION_REQUEST (the partner answered MISSION_ITEM)


@dataclass(frozen=True)
class _Done:
    """The last finished upload, to re-ACK a repeated final item (our ACK was lost)."""

    partner: tuple[int, int]
    mission_type: int
    last_seq: int
    result: int
    until_s: float


_TRANSITIONS: dict[tuple[UploadState, str], str] = {
    (UploadState.IDLE, "MISSION_COUNT"): "_start_upload",
    (UploadState.RECEIVING, "MISSION_COUNT"): "_count_while_receiving",
    (UploadState.RECEIVING, "MISSION_ITEM_INT"): "_item",
    (UploadState.IDLE, "MISSION_ITEM_INT"): "_item_after_done",
    (UploadState.RECEIVING, "MISSION_ITEM"): "_legacy_item",       # MAVProxy 1.8 uploads these
    (UploadState.IDLE, "MISSION_ITEM"): "_item_after_done",
    (UploadState.RECEIVING, "MISSION_ACK"): "_ack_while_receiving",
    (UploadState.IDLE, "MISSION_ACK"): "_ack_download",
    (UploadState.IDLE, "MISSION_CLEAR_ALL"): "_clear",
    (UploadState.RECEIVING, "MISSION_CLEAR_ALL"): "_busy_clear",
    (UploadState.IDLE, "MISSION_REQUEST_LIST"): "_request_list",
    (UploadState.RECEIVING, "MISSION_REQUEST_LIST"): "_request_list",
    (UploadState.IDLE, "MISSION_REQUEST_INT"): "_request_item",
    (UploadState.RECEIVING, "MISSION_REQUEST_INT"): "_request_item",
    (UploadState.IDLE, "MISSION_REQUEST"): "_request_item",        # legacy: answered with ITEM_INT
    (UploadState.RECEIVING, "MISSION_REQUEST"): "_request_item",
    (UploadState.IDLE, "MISSION_SET_CURRENT"): "_set_current_msg",
    (UploadState.RECEIVING, "MISSION_SET_CURRENT"): "_set_current_msg",
}


class MissionServer:
    """The vehicle's mission store and protocol machine for one system id.

    ``uploads_denied``: a reason string while uploads and clears are refused (e.g. flying) ->
    MISSION_ACK DENIED; None when allowed. ``validators`` maps mission_type -> Validator.
    """

    def __init__(self, sysid: int, compid: int = AUTOPILOT_COMPID,
                 validators: Mapping[int, Validator] | None = None) -> None:
        self.sysid = sysid
        self.compid = compid
        self.validators: dict[int, Validator] = {MISSION: validate_mission, FENCE: validate_fence,
                                                 RALLY: validate_rally}
        self.validators.update(validators or {})
        self.uploads_denied: str | None = None
        self.state = UploadState.IDLE
        self.current_seq = 0
        self.mission_state = mavlink2.MISSION_STATE_NO_MISSION
        self._plans: dict[int, tuple[Item, ...]] = {t: () for t in STORED_TYPES}
        self._decoded: dict[int, object] = {t: None for t in STORED_TYPES}
        self._upload: _Upload | None = None
        self._done: _Done | None = None
        self._snapshots: dict[tuple[int, int, int], tuple[tuple[Item, ...], float]] = {}

    # ------------------------------------------------------------------ public API

    def plan(self, mission_type: int = MISSION) -> tuple[Item, ...]:
        """The stored items of ``mission_type``, verbatim as uploaded."""
        return self._plans[mission_type]

    def decoded(self, mission_type: int = MISSION) -> object:
        """What the validator returned for the stored plan (None when empty)."""
        return self._decoded[mission_type]

    def handle(self, msg: Message, now_s: float) -> Step:
        """React to one received message; ``now_s``: link wall time [s]."""
        name = msg.get_type()
        handler = _TRANSITIONS.get((self.state, name))
        if handler is None or not addressed_to(msg, self.sysid, self.compid):
            return EMPTY
        mtype = getattr(msg, "mission_type", MISSION)
        if name != "MISSION_SET_CURRENT" and mtype not in STORED_TYPES and not (
                name == "MISSION_CLEAR_ALL" and mtype == ALL):
            return self._ack(source(msg), mtype, mavlink2.MAV_MISSION_UNSUPPORTED,
                             f"mission_type {mtype} not supported")
        return getattr(self, handler)(msg, now_s)

    def tick(self, now_s: float) -> Step:
        """Timers: re-request a missing item, cancel after MAX_RETRIES, expire snapshots."""
        self._snapshots = {k: v for k, v in self._snapshots.items() if now_s < v[1]}
        if self._done is not None and now_s >= self._done.until_s:
            self._done = None
        up = self._upload
        if up is None or now_s < up.deadline_s:
            return EMPTY
        if up.retries < MAX_RETRIES:
            up.retries += 1
            up.deadline_s = now_s + ITEM_TIMEOUT_S
            up.legacy = not up.legacy   # perhaps a partner that answers only the other kind
            return Step((self._request(up),))
        return self._fail(up, mavlink2.MAV_MISSION_OPERATION_CANCELLED,
                          f"mission upload timed out waiting for item {len(up.items)}", now_s)

    def set_current(self, seq: int) -> Step:
        """Make item ``seq`` current (MISSION_SET_CURRENT, command 224 hook)."""
        n = len(self._plans[MISSION])
        if not 0 <= seq < n:
            return Step(statustext(f"set current: item {seq} not in plan of {n} items"))
        return self._current_to(seq)

    def set_mission_state(self, mission_state: int) -> Step:
        """The executor's MISSION_STATE; MISSION_CURRENT is sent when it changes."""
        if mission_state == self.mission_state:
            return EMPTY
        self.mission_state = mission_state
        return Step((self.mission_current(),))

    def item_reached(self, seq: int) -> Step:
        """MISSION_ITEM_REACHED hook for the executor."""
        return Step((mavlink2.MAVLink_mission_item_reached_message(seq),))

    def mission_current(self) -> Message:
        """MISSION_CURRENT for streaming (the shell sends it at 1 Hz too)."""
        return mavlink2.MAVLink_mission_current_message(self.current_seq, len(self._plans[MISSION]),
                                                        self.mission_state)

    # ------------------------------------------------------------------ helpers

    def _ack(self, to: tuple[int, int], mtype: int, result: int, reason: str = "") -> Step:
        ack = mavlink2.MAVLink_mission_ack_message(to[0], to[1], result, mtype)
        sev = mavlink2.MAV_SEVERITY_ERROR if result != mavlink2.MAV_MISSION_ACCEPTED else mavlink2.MAV_SEVERITY_INFO
        # the reason goes first so that a client that stops at the ACK already holds it
        return Step((statustext(reason, sev) if reason else ()) + (ack,))

    def _request(self, up: _Upload) -> Message:
        if up.legacy:
            return mavlink2.MAVLink_mission_request_message(up.partner[0], up.partner[1], len(up.items),
                                                            up.mission_type)
        return mavlink2.MAVLink_mission_request_int_message(up.partner[0], up.partner[1], len(up.items),
                                                            up.mission_type)

    def _current_to(self, seq: int) -> Step:
        if seq == self.current_seq:
            return Step((self.mission_current(),))
        self.current_seq = seq
        return Step((self.mission_current(),), (CurrentChanged(seq),))

    def _replace(self, mtype: int, items: tuple[Item, ...], decoded: object) -> Step:
        self._plans[mtype] = items
        self._decoded[mtype] = decoded
        if mtype != MISSION:
            return EMPTY
        self.mission_state = (mavlink2.MISSION_STATE_NOT_STARTED if items else mavlink2.MISSION_STATE_NO_MISSION)
        self.current_seq = -1          # force a change notice
        return self._current_to(0)

    def _fail(self, up: _Upload, result: int, reason: str, now_s: float, last_seq: int | None = None) -> Step:
        """End the upload with ``result``; ``last_seq``: the item answered (a repeat of it is re-ACKed)."""
        self._upload = None
        self.state = UploadState.IDLE
        self._done = _Done(up.partner, up.mission_type, up.count - 1 if last_seq is None else last_seq, result,
                           now_s + TRANSFER_TIMEOUT_S)
        return self._ack(up.partner, up.mission_type, result, reason) + Step(
            events=(UploadFailed(up.mission_type, result, reason),))

    # ------------------------------------------------------------------ transitions

    def _start_upload(self, msg: Message, now_s: float) -> Step:
        who, mtype = source(msg), msg.mission_type
        if self.uploads_denied is not None:
            return self._ack(who, mtype, mavlink2.MAV_MISSION_DENIED, f"mission upload denied: {self.uploads_denied}")
        if msg.count > MAX_ITEMS:
            return self._ack(who, mtype, mavlink2.MAV_MISSION_NO_SPACE,
                             f"mission of {msg.count} items exceeds {MAX_ITEMS}")
        if msg.count == 0:
            return self._clear_types(who, mtype, (mtype,))
        self._done = None
        self._upload = _Upload(who, mtype, msg.count, [], now_s + ITEM_TIMEOUT_S)
        self.state = UploadState.RECEIVING
        return Step((self._request(self._upload),))

    def _count_while_receiving(self, msg: Message, now_s: float) -> Step:
        up = self._upload
        assert up is not None
        who = source(msg)
        if who != up.partner or msg.mission_type != up.mission_type:
            return self._ack(who, msg.mission_type, mavlink2.MAV_MISSION_DENIED, "mission transfer busy")
        if msg.count == up.count:       # a repeated COUNT: ask again for what we still need
            up.deadline_s = now_s + ITEM_TIMEOUT_S
            return Step((self._request(up),))
        self._upload, self.state = None, UploadState.IDLE   # the GCS started over
        return self._start_upload(msg, now_s)

    def _legacy_item(self, msg: Message, now_s: float) -> Step:
        up = self._upload
        assert up is not None
        if source(msg) != up.partner or msg.mission_type != up.mission_type:
            return EMPTY
        return self._item(int_item(msg), now_s, legacy=True)

    def _item(self, msg: Message, now_s: float, legacy: bool = False) -> Step:
        up = self._upload
        assert up is not None
        if source(msg) != up.partner or msg.mission_type != up.mission_type:
            return EMPTY
        if legacy:
            up.legacy = True            # a legacy partner: ask it the legacy way
        expected = len(up.items)
        if msg.seq < expected:          # duplicate of an item we hold
            return EMPTY
        if msg.seq > expected:          # out of sequence: drop it, ask for the expected one
            up.deadline_s = now_s + ITEM_TIMEOUT_S
            return Step((self._request(up),))
        try:
            ITEM_CHECKS[up.mission_type](msg)
        except PlanError as err:        # a bad item ends the upload now, the stored plan untouched
            return self._fail(up, err.result, str(err), now_s, last_seq=msg.seq)
        up.items.append(msg)
        up.retries = 0
        up.deadline_s = now_s + ITEM_TIMEOUT_S
        if len(up.items) < up.count:
            return Step((self._request(up),))
        return self._finish(up, now_s)

    def _finish(self, up: _Upload, now_s: float) -> Step:
        items = tuple(up.items)
        try:
            decoded = self.validators[up.mission_type](items)
        except PlanError as err:
            return self._fail(up, err.result, str(err), now_s)
        self._upload, self.state = None, UploadState.IDLE
        self._done = _Done(up.partner, up.mission_type, up.count - 1, mavlink2.MAV_MISSION_ACCEPTED,
                           now_s + TRANSFER_TIMEOUT_S)
        return (self._ack(up.partner, up.mission_type, mavlink2.MAV_MISSION_ACCEPTED)
                + Step(events=(PlanAccepted(up.mission_type, items, decoded),))
                + self._replace(up.mission_type, items, decoded))

    def _item_after_done(self, msg: Message, now_s: float) -> Step:
        d = self._done
        if d is None or source(msg) != d.partner or msg.mission_type != d.mission_type or msg.seq != d.last_seq:
            return EMPTY
        return self._ack(d.partner, d.mission_type, d.result)

    def _ack_while_receiving(self, msg: Message, now_s: float) -> Step:
        up = self._upload
        assert up is not None
        if source(msg) != up.partner or msg.mission_type != up.mission_type:
            return self._ack_download(msg, now_s)
        # the GCS cancelled its upload: keep the old plan, no reply (it already gave up)
        self._upload, self.state = None, UploadState.IDLE
        return Step(events=(UploadFailed(up.mission_type, msg.type, "upload cancelled by the ground station"),))

    def _ack_download(self, msg: Message, now_s: float) -> Step:
        self._snapshots.pop((*source(msg), msg.mission_type), None)
        return EMPTY

    def _clear(self, msg: Message, now_s: float) -> Step:
        who = source(msg)
        if self.uploads_denied is not None:
            return self._ack(who, msg.mission_type, mavlink2.MAV_MISSION_DENIED,
                             f"mission clear denied: {self.uploads_denied}")
        types = STORED_TYPES if msg.mission_type == ALL else (msg.mission_type,)
        return self._clear_types(who, msg.mission_type, types)

    def _clear_types(self, who: tuple[int, int], ack_type: int, types: Sequence[int]) -> Step:
        out = self._ack(who, ack_type, mavlink2.MAV_MISSION_ACCEPTED)
        for t in types:
            out = out + Step(events=(PlanCleared(t),)) + self._replace(t, (), None)
        return out

    def _busy_clear(self, msg: Message, now_s: float) -> Step:
        return self._ack(source(msg), msg.mission_type, mavlink2.MAV_MISSION_DENIED, "mission transfer busy")

    def _request_list(self, msg: Message, now_s: float) -> Step:
        who = source(msg)
        plan = self._plans[msg.mission_type]
        self._snapshots[(*who, msg.mission_type)] = (plan, now_s + TRANSFER_TIMEOUT_S)
        return Step((mavlink2.MAVLink_mission_count_message(who[0], who[1], len(plan), msg.mission_type),))

    def _request_item(self, msg: Message, now_s: float) -> Step:
        who = source(msg)
        key = (*who, msg.mission_type)
        plan = self._snapshots[key][0] if key in self._snapshots else self._plans[msg.mission_type]
        if key in self._snapshots:
            self._snapshots[key] = (plan, now_s + TRANSFER_TIMEOUT_S)
        if not 0 <= msg.seq < len(plan):
            return self._ack(who, msg.mission_type, mavlink2.MAV_MISSION_INVALID_SEQUENCE,
                             f"requested item {msg.seq} of a plan of {len(plan)}")
        return Step((readdress(plan[msg.seq], who[0], who[1], mission_type=msg.mission_type),))

    def _set_current_msg(self, msg: Message, now_s: float) -> Step:
        return self.set_current(msg.seq)
