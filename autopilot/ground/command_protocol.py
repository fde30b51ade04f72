"""COMMAND_LONG / COMMAND_INT -> COMMAND_ACK, sans-I/O (docs/protocols.md §4).

Design rules:
1. The machine decides and acknowledges; it never acts. Accepted actions come out as events
   (``ArmRequested``, ``MissionStartRequested`` ...) for the shell to execute.
2. ``handle(msg, now_s, status)`` takes the vehicle's current ``VehicleStatus``; arming also asks
   the ``arm_check`` callback, which returns a reason while no valid mission and envelope are
   loaded (or the vehicle is outside its envelope) and None when arming may proceed. A reason
   that is a ``NotReady`` (waiting fixes it: the estimator has no valid position yet) is
   answered TEMPORARILY_REJECTED, as common.xml describes that result ("can't arm because have
   not got GPS lock") and PX4 answers arm commands its checks refuse; any other DENIED.
3. Handlers per command id are in ``_HANDLERS``; an id not there answers UNSUPPORTED (3).
4. Retries: MAVSDK repeats a command with ``confirmation`` incremented. A repeat (same sender,
   command and params, higher confirmation, within DEDUP_WINDOW_S) is answered with the same
   messages again and no events: it is never executed twice.
Unused params are NaN (MAVSDK); COMMAND_INT x/y/z stand for params 5/6/7.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from contracts.ground.dialect import AUTOPILOT_COMPID, Message, addressed_to, mavlink2, source
from contracts.ground.modes import FlightMode, mode_from_px4
from contracts.ground.step import Step, statustext

M = mavlink2
#: a repeated command older than this is a new command [s]
DEDUP_WINDOW_S = 3.0
#: COMPONENT_ARM_DISARM param2 magic that forces (PX4/ArduPilot convention)
FORCE_MAGIC = 21196.0
#: what AUTOPILOT_VERSION advertises: MISSION_FENCE and MISSION_RALLY because FENCE and RALLY plans are
#: stored and served (QGroundControl transfers neither plan type without these bits)
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2)


class NotReady(str):
    """A refusal's reason that waiting fixes (answered TEMPORARILY_REJECTED, rule 2)."""


def _refused(reason: str) -> int:
    return M.MAV_RESULT_TEMPORARILY_REJECTED if isinstance(reason, NotReady) else M.MAV_RESULT_DENIED


@dataclass(frozen=True)
class VehicleStatus:
    """What the command machine needs to decide; ``home``: the HOME_POSITION message the
    vehicle's telemetry sends now (autopilot/ground/telemetry.py), None before it has one;
    ``estimator``: its ESTIMATOR_STATUS now, None without one (the state feed, or not aligned)."""

    armed: bool
    landed: bool
    mode: FlightMode
    mission_items: int
    home: Message | None = None
    estimator: Message | None = None


@dataclass(frozen=True)
class ArmRequested:
    arm: bool
    forced: bool


@dataclass(frozen=True)
class TakeoffRequested:
    altitude_m: float | None      # None: the vehicle's default


@dataclass(frozen=True)
class LandRequested:
    pass


@dataclass(frozen=True)
class MissionStartRequested:
    first_item: int
    last_item: int | None         # None: to the end


@dataclass(frozen=True)
class ModeRequested:
    mode: FlightMode


@dataclass(frozen=True)
class MessageIntervalRequested:
    message_id: int
    interval_us: int              # -1 disable, 0 default rate


@dataclass(frozen=True)
class MissionCurrentRequested:
    seq: int


@dataclass(frozen=True)
class _Outcome:
    result: int
    reason: str = ""
    extra: tuple[Message, ...] = ()
    events: tuple[object, ...] = ()


@dataclass
class _Seen:
    params: tuple
    confirmation: int
    t_s: float
    messages: tuple[Message, ...] = field(default_factory=tuple)


def _nan_or(v: float, default: float) -> float:
    return default if math.isnan(v) else v


class CommandServer:
    def __init__(self, sysid: int, uid: int, arm_check: Callable[[], "str | None"],
                 compid: int = AUTOPILOT_COMPID, flight_sw_version: int = 0x00010000,
                 takeoff_land: "str | None" = None,
                 start_check: "Callable[[], str | None] | None" = None) -> None:
        """``takeoff_land``: None when the vehicle can take off and land, else the reason it
        cannot (answered with UNSUPPORTED to NAV_TAKEOFF / NAV_LAND and those modes).
        ``start_check``: asked at a mission start (MISSION_START, DO_SET_MODE AUTO.MISSION) after
        ``arm_check``: None when the stored plan can be flown now, else why not (DENIED)."""
        self.sysid, self.compid, self.uid = sysid, compid, uid
        self.takeoff_land = takeoff_land
        self.arm_check = arm_check
        self.start_check = start_check
        self.flight_sw_version = flight_sw_version
        self._seen: dict[tuple[int, int, int], _Seen] = {}

    def handle(self, msg: Message, now_s: float, status: VehicleStatus) -> Step:
        kind = msg.get_type()
        if kind not in ("COMMAND_LONG", "COMMAND_INT") or not addressed_to(msg, self.sysid, self.compid):
            return Step()
        if kind == "COMMAND_LONG":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
            confirmation = msg.confirmation
        else:
            p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
            confirmation = 0
        who = source(msg)
        key = (*who, msg.command)
        comparable = tuple("nan" if math.isnan(v) else v for v in p)
        seen = self._seen.get(key)
        if (seen is not None and confirmation > seen.confirmation and seen.params == comparable
                and now_s - seen.t_s <= DEDUP_WINDOW_S):
            seen.confirmation = confirmation
            return Step(seen.messages)               # a retry: same answer, nothing re-executed
        handler = _HANDLERS.get(msg.command)
        out = handler(self, p, status) if handler else _Outcome(M.MAV_RESULT_UNSUPPORTED,
                                                               f"command {msg.command} not supported")
        ack = M.MAVLink_command_ack_message(msg.command, out.result, 0, 0, who[0], who[1])
        sev = M.MAV_SEVERITY_WARNING
        messages = (statustext(out.reason, sev) if out.reason else ()) + (ack,) + out.extra
        self._seen[key] = _Seen(comparable, confirmation, now_s, messages)
        return Step(messages, out.events)

    # ------------------------------------------------------------------ replies

    def autopilot_version(self) -> Message:
        return M.MAVLink_autopilot_version_message(CAPABILITIES, self.flight_sw_version, 0, 0, 0, [0] * 8, [0] * 8,
                                                   [0] * 8, 0, 0, self.uid)

    # ------------------------------------------------------------------ commands

    def _arm(self, p: tuple, s: VehicleStatus) -> _Outcome:
        forced = p[1] == FORCE_MAGIC
        if p[0] == 1.0:
            if s.armed:
                return _Outcome(M.MAV_RESULT_ACCEPTED)
            reason = None if forced else self.arm_check()
            if reason is not None:
                return _Outcome(_refused(reason), f"Arming denied: {reason}")
            return _Outcome(M.MAV_RESULT_ACCEPTED, events=(ArmRequested(True, forced),))
        if p[0] == 0.0:
            if not s.armed:
                return _Outcome(M.MAV_RESULT_ACCEPTED)
            if not s.landed and not forced:
                return _Outcome(M.MAV_RESULT_TEMPORARILY_REJECTED, "Disarming denied: not landed")
            return _Outcome(M.MAV_RESULT_ACCEPTED, events=(ArmRequested(False, forced),))
        return _Outcome(M.MAV_RESULT_DENIED, f"arm/disarm: param1 must be 0 or 1, got {p[0]}")

    def _takeoff(self, p: tuple, s: VehicleStatus) -> _Outcome:
        if self.takeoff_land is not None:
            return _Outcome(M.MAV_RESULT_UNSUPPORTED, f"Takeoff: {self.takeoff_land}")
        if not s.armed:
            return _Outcome(M.MAV_RESULT_TEMPORARILY_REJECTED, "Takeoff denied: not armed")
        alt = None if math.isnan(p[6]) else p[6]
        return _Outcome(M.MAV_RESULT_ACCEPTED, events=(TakeoffRequested(alt),))

    def _land(self, p: tuple, s: VehicleStatus) -> _Outcome:
        if self.takeoff_land is not None:
            return _Outcome(M.MAV_RESULT_UNSUPPORTED, f"Land: {self.takeoff_land}")
        if not s.armed:
            return _Outcome(M.MAV_RESULT_TEMPORARILY_REJECTED, "Land denied: not armed")
        return _Outcome(M.MAV_RESULT_ACCEPTED, events=(LandRequested(),))

    def _mission_start(self, p: tuple, s: VehicleStatus, first: float = math.nan, last: float = math.nan
                       ) -> _Outcome:
        reason = self.arm_check()
        if reason is not None:
            return _Outcome(_refused(reason), f"Mission start denied: {reason}")
        if s.mission_items == 0:
            return _Outcome(M.MAV_RESULT_DENIED, "Mission start denied: no mission")
        reason = self.start_check() if self.start_check is not None else None
        if reason is not None:
            return _Outcome(M.MAV_RESULT_DENIED, f"Mission start denied: {reason}")
        f, l_ = int(_nan_or(first, 0.0)), _nan_or(last, -1.0)
        last_item = None if l_ < 0 else int(l_)
        if not 0 <= f < s.mission_items or (last_item is not None and not f <= last_item < s.mission_items):
            return _Outcome(M.MAV_RESULT_DENIED, f"Mission start denied: items {f}..{last_item} not in plan")
        return _Outcome(M.MAV_RESULT_ACCEPTED, events=(MissionStartRequested(f, last_item),))

    def _cmd_mission_start(self, p: tuple, s: VehicleStatus) -> _Outcome:
        return self._mission_start(p, s, p[0], p[1])

    def _set_mode(self, p: tuple, s: VehicleStatus) -> _Outcome:
        if math.isnan(p[0]) or not int(p[0]) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return _Outcome(M.MAV_RESULT_DENIED, "set mode: only custom (PX4-layout) modes are supported")
        mode = mode_from_px4(int(_nan_or(p[1], 0)), int(_nan_or(p[2], 0)))
        if mode is None:
            return _Outcome(M.MAV_RESULT_DENIED, f"set mode: mode {p[1]:g}.{p[2]:g} not supported")
        if mode is FlightMode.MISSION:          # MAVSDK's start_mission(): honoured like MISSION_START
            return self._mission_start(p, s)
        if mode in (FlightMode.TAKEOFF, FlightMode.LAND, FlightMode.RTL) and self.takeoff_land is not None:
            return _Outcome(M.MAV_RESULT_UNSUPPORTED, f"set mode {mode.name}: {self.takeoff_land}")
        if mode in (FlightMode.TAKEOFF, FlightMode.LAND) and not s.armed:
            return _Outcome(M.MAV_RESULT_TEMPORARILY_REJECTED, f"set mode {mode.name}: not armed")
        return _Outcome(M.MAV_RESULT_ACCEPTED, events=(ModeRequested(mode),))

    def _set_interval(self, p: tuple, s: VehicleStatus) -> _Outcome:
        mid = int(_nan_or(p[0], -1))
        if mid not in M.mavlink_map or math.isnan(p[1]):
            return _Outcome(M.MAV_RESULT_DENIED, f"set interval: bad message id {p[0]} or interval")
        return _Outcome(M.MAV_RESULT_ACCEPTED, events=(MessageIntervalRequested(mid, int(p[1])),))

    def _request_message(self, p: tuple, s: VehicleStatus) -> _Outcome:
        mid = int(_nan_or(p[0], -1))
        if mid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return _Outcome(M.MAV_RESULT_ACCEPTED, extra=(self.autopilot_version(),))
        if mid == M.MAVLINK_MSG_ID_HOME_POSITION:
            return self._get_home(p, s)
        if mid == M.MAVLINK_MSG_ID_ESTIMATOR_STATUS:
            if s.estimator is None:
                return _Outcome(M.MAV_RESULT_DENIED, "request message: no ESTIMATOR_STATUS (no estimator: the state "
                                                     "feed, or not aligned yet)")
            return _Outcome(M.MAV_RESULT_ACCEPTED, extra=(s.estimator,))
        return _Outcome(M.MAV_RESULT_DENIED, f"request message: {p[0]} not available")

    def _set_current(self, p: tuple, s: VehicleStatus) -> _Outcome:
        seq = _nan_or(p[0], -1.0)
        if not (seq == int(seq) and 0 <= seq < s.mission_items):
            return _Outcome(M.MAV_RESULT_DENIED, f"set mission current: item {p[0]} not in plan")
        return _Outcome(M.MAV_RESULT_ACCEPTED, events=(MissionCurrentRequested(int(seq)),))

    def _get_home(self, p: tuple, s: VehicleStatus) -> _Outcome:
        if s.home is None:
            return _Outcome(M.MAV_RESULT_TEMPORARILY_REJECTED, "home position: no state from the simulator yet")
        return _Outcome(M.MAV_RESULT_ACCEPTED, extra=(s.home,))

    def _capabilities(self, p: tuple, s: VehicleStatus) -> _Outcome:
        return _Outcome(M.MAV_RESULT_ACCEPTED, extra=(self.autopilot_version(),))


_HANDLERS: dict[int, Callable[[CommandServer, tuple, VehicleStatus], _Outcome]] = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: CommandServer._arm,                    # 400
    M.MAV_CMD_NAV_TAKEOFF: CommandServer._takeoff,                         # 22
    M.MAV_CMD_NAV_LAND: CommandServer._land,                               # 21
    M.MAV_CMD_MISSION_START: CommandServer._cmd_mission_start,             # 300
    M.MAV_CMD_DO_SET_MODE: CommandServer._set_mode,                        # 176
    M.MAV_CMD_SET_MESSAGE_INTERVAL: CommandServer._set_interval,           # 511
    M.MAV_CMD_REQUEST_MESSAGE: CommandServer._request_message,             # 512
    M.MAV_CMD_DO_SET_MISSION_CURRENT: CommandServer._set_current,          # 224
    M.MAV_CMD_GET_HOME_POSITION: CommandServer._get_home,                  # 410
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: CommandServer._capabilities,  # 520
}
