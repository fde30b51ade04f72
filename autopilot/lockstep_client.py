"""Autopilot side of the lockstep link (thin I/O shell over ``contracts.lockstep_codec``).

Usage (one vehicle, instance i, MAVLink system id i + 1)::

    client = LockstepClient(instance=i, base_port=4560)
    ann = client.connect()                  # retries connect, sends HEARTBEAT, reads announcement
    while True:
        tick = client.recv_state()          # TickState(time_us, FleetState with one row, extras, battery)
        client.send_actuators(tick.time_us, controls)   # answers exactly this tick

Raw feed (announcement SENS_FEED 1, ``announcement.sensor_feed == "raw"``): ``recv_raw()``
instead of ``recv_vehicle()``; its ``RawVehicleTick`` carries the vehicle's raw sensors
(``VehicleSensors``: HIL_SENSOR and the HIL_GPS delivered with it) and the truth of
HIL_STATE_QUATERNION for the record, and no state: reading a pose off it is an AttributeError.
Each receive path refuses the other feed's bundle with one line.

Battery: ``tick.battery`` is the latest ``BatteryState`` the simulator sent (BATTERY_STATUS on
tick 0 and every 100 ms of sim time; its ``time_us`` says which tick carried it), None when the
plant has no battery (``announcement.has_battery``; the frame is also kept in ``extras``).

Blocking socket with timeouts; every failure raises ``LockstepClientError`` with one line.
Contract: contracts/LOCKSTEP.md.
"""
from __future__ import annotations

import select
import socket
import struct
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from contracts.battery_state import MSG_BATTERY_STATUS, BatteryState, decode_battery_status
from contracts.fleet_state import FleetState
from contracts.hil_state import HilStateTruth
from contracts.lockstep_codec import (ACT_MODE_CODE, AUTOPILOT_COMPID, BATTERY_PERIODS_US, EULER_RATE_NAME,
                                      LOCKSTEP_PROTOCOL_VERSION, MAV_AUTOPILOT_GENERIC,
                                      MAV_MODE_FLAG_SAFETY_ARMED, MAV_TYPE_HEXAROTOR, MSG_ATTITUDE,
                                      MSG_DEBUG_VECT, MSG_EXTENDED_SYS_STATE, MSG_HEARTBEAT, MSG_NAMED_VALUE_INT,
                                      MSG_ODOMETRY, SENSOR_FEED_CODE, actuator_frame, decode_attitude,
                                      decode_debug_vect, decode_landed, decode_named_value_int, decode_odometry,
                                      decode_vehicle_bundle, heartbeat_frame, vehicle_state_from_wire)
from contracts.mavlink_frame import Frame, FrameError, FrameParser
from contracts.raw_bundle import assemble_raw_bundle, decode_raw_bundle
from contracts.raw_sensors import VehicleSensors
from contracts.sensor_codec import MSG_HIL_SENSOR

_MODE_BY_CODE = {v: k for k, v in ACT_MODE_CODE.items()}
_FEED_BY_CODE = {v: k for k, v in SENSOR_FEED_CODE.items()}
_REQUIRED = ("LS_VER", "ACT_MODE", "PHYS_DT_US", "XCHG_DT_US", "N_VEH", "BAT_PER_US", "SENS_FEED")


class LockstepClientError(RuntimeError):
    """Connection refused/timed out, link closed, malformed frame, or bad announcement."""


class LinkClosed(LockstepClientError):
    """The simulator closed the link (its run ended, or it stopped)."""


@dataclass(frozen=True)
class Announcement:
    """What the simulator announced right after accept (README: "Connect-time announcement")."""

    protocol_version: int
    actuator_mode: str  # "rotor" | "channel"
    dt_us: int           # the physics step [us]
    exchange_us: int     # the lockstep exchange period [us], a whole multiple of dt_us
    n_vehicles: int
    battery_period_us: int = 0  # BATTERY_STATUS period in sim time [us]; 0: the plant has no battery
    sensor_feed: str = "state"  # "state" (ODOMETRY bundles, recv_vehicle) | "raw" (HIL_SENSOR bundles, recv_raw)

    @property
    def exchange_steps(self) -> int:
        """Physics steps per exchange."""
        return self.exchange_us // self.dt_us

    @property
    def has_battery(self) -> bool:
        return self.battery_period_us > 0


class VehicleTick(NamedTuple):
    """One tick bundle decoded straight into Python floats in W / FLU (the autopilot's fast
    path; the same values as ``recv_state`` and ``quantise_state``: float32 widened, signs
    flipped, both exact)."""

    time_us: int
    pos_w_m: tuple[float, float, float]
    vel_w_mps: tuple[float, float, float]
    euler_rad: tuple[float, float, float]
    omega_b_rps: tuple[float, float, float]
    on_ground: bool
    extras: tuple[Frame, ...]
    battery: BatteryState | None = None  # the latest BATTERY_STATUS received (module docstring)


class RawVehicleTick(NamedTuple):
    """One raw-feed tick bundle (module docstring): the sensors as the autopilot holds them
    (``sensors.time_us`` = ``time_us``, the tick stamp), the truth for the record only, the
    DEBUG_FLOAT_ARRAY and BATTERY_STATUS frames as extras and the latest battery state. It has no
    state fields: the pose is the estimator's."""

    time_us: int
    sensors: VehicleSensors
    truth: HilStateTruth
    extras: tuple[Frame, ...]
    battery: BatteryState | None = None


@dataclass(frozen=True)
class TickState:
    """One received tick bundle: its time [us], the vehicle's state (FleetState, one row, W/FLU),
    any other frames of the bundle (room for relayed data) and the latest battery state."""

    time_us: int
    state: FleetState
    extras: tuple[Frame, ...] = ()
    battery: BatteryState | None = None


class LockstepClient:
    """instance: vehicle index i (port base_port + i, sysid i + 1).
    connect_timeout_s: how long connect() retries [s]; recv_timeout_s: bound per receive [s]."""

    def __init__(self, instance: int, host: str = "127.0.0.1", base_port: int = 4560,
                 connect_timeout_s: float = 10.0, recv_timeout_s: float = 10.0) -> None:
        self.instance = instance
        self.sysid = instance + 1
        self.address = (host, base_port + instance)
        self.connect_timeout_s = connect_timeout_s
        self.recv_timeout_s = recv_timeout_s
        self._sock: socket.socket | None = None
        self._parser = FrameParser()
        self._frames: list[Frame] = []
        self._seq = 0
        self.announcement: Announcement | None = None
        self.battery: BatteryState | None = None  # the latest BATTERY_STATUS, decoded

    # ------------------------------------------------------------------ link

    def connect(self) -> Announcement:
        deadline = time.monotonic() + self.connect_timeout_s
        while True:
            try:
                sock = socket.create_connection(self.address, timeout=max(0.05, deadline - time.monotonic()))
                break
            except OSError as err:
                if time.monotonic() >= deadline:
                    raise LockstepClientError(f"cannot connect to {self.address[0]}:{self.address[1]} within "
                                              f"{self.connect_timeout_s} s ({err.strerror or err})") from None
                time.sleep(0.02)  # shell-side retry back-off (wall time; not core code)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        # Blocking socket with kernel time-outs (SO_RCVTIMEO / SO_SNDTIMEO) instead of a Python
        # time-out: the latter costs a poll() before every recv and every send, two extra
        # system calls per lockstep tick. An expired kernel time-out raises BlockingIOError.
        sock.settimeout(None)
        whole = int(self.recv_timeout_s)
        bound = struct.pack("ll", whole, int((self.recv_timeout_s - whole) * 1e6))
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, bound)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO, bound)
        self._sock = sock
        self.send_raw(heartbeat_frame(self._next_seq(), self.sysid, AUTOPILOT_COMPID,
                                      MAV_TYPE_HEXAROTOR, MAV_AUTOPILOT_GENERIC, MAV_MODE_FLAG_SAFETY_ARMED))
        values: dict[str, int] = {}
        while not all(k in values for k in _REQUIRED):
            f = self._next_frame()
            if f.msg_id == MSG_NAMED_VALUE_INT:
                name, value = decode_named_value_int(f)
                values[name] = value
                if name == "LS_VER" and value != LOCKSTEP_PROTOCOL_VERSION:
                    raise LockstepClientError(f"the simulator speaks lockstep protocol {value}, this autopilot "
                                              f"{LOCKSTEP_PROTOCOL_VERSION}: run matching versions")
            elif f.msg_id != MSG_HEARTBEAT:
                raise LockstepClientError(f"unexpected message id {f.msg_id} in the announcement")
        if values["PHYS_DT_US"] <= 0 or values["XCHG_DT_US"] <= 0 or values["XCHG_DT_US"] % values["PHYS_DT_US"]:
            raise LockstepClientError(f"announced exchange period {values['XCHG_DT_US']} us is not a whole multiple "
                                      f"of the physics step {values['PHYS_DT_US']} us")
        if values["ACT_MODE"] not in _MODE_BY_CODE:
            raise LockstepClientError(f"announced ACT_MODE {values['ACT_MODE']} is neither 0 (rotor) nor 1 (channel)")
        if values["BAT_PER_US"] not in BATTERY_PERIODS_US:
            raise LockstepClientError(f"announced BAT_PER_US {values['BAT_PER_US']} is neither 0 (no battery) nor "
                                      f"{BATTERY_PERIODS_US[1]} (BATTERY_STATUS every 100 ms)")
        if values["SENS_FEED"] not in _FEED_BY_CODE:
            raise LockstepClientError(f"announced SENS_FEED {values['SENS_FEED']} is neither 0 (state) nor 1 (raw)")
        self.announcement = Announcement(values["LS_VER"], _MODE_BY_CODE[values["ACT_MODE"]],
                                         values["PHYS_DT_US"], values["XCHG_DT_US"], values["N_VEH"],
                                         values["BAT_PER_US"], _FEED_BY_CODE[values["SENS_FEED"]])
        return self.announcement

    def wait_readable(self, timeout_s: float) -> bool:
        """True once data from the simulator waits to be read (frames already parsed, or a
        readable socket) within ``timeout_s`` wall seconds. For the start-up wait for tick 0,
        which the simulator sends only once every vehicle is connected: longer than the bound
        of one receive."""
        if self._frames:
            return True
        return bool(select.select([self._sock], [], [], max(0.0, timeout_s))[0])

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> "LockstepClient":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ receive

    def _recv(self) -> bytes:
        try:
            data = self._sock.recv(65536)
        except (BlockingIOError, socket.timeout):
            raise LockstepClientError(f"no data from the simulator for {self.recv_timeout_s} s") from None
        except OSError as err:
            raise LockstepClientError(f"lockstep link failed: {err.strerror or err}") from None
        if not data:
            raise LinkClosed("the simulator closed the lockstep link")
        return data

    def _feed(self, data: bytes) -> None:
        for item in self._parser.feed(data):
            if isinstance(item, FrameError):
                raise LockstepClientError(f"malformed frame from the simulator: {item.reason}")
            self._frames.append(item)

    def _next_frame(self) -> Frame:
        while not self._frames:
            self._feed(self._recv())
        return self._frames.pop(0)

    def _next_bundle(self) -> tuple[Frame, dict[int, Frame], list[Frame]]:
        """Frames up to and including the next ODOMETRY: (odometry, bundle parts by id, extras)."""
        parts: dict[int, Frame] = {}
        extras: list[Frame] = []
        while True:
            f = self._next_frame()
            if f.msg_id == MSG_ODOMETRY:
                return f, parts, extras
            if f.msg_id == MSG_HIL_SENSOR:
                raise LockstepClientError("the simulator sends the raw sensor feed (HIL_SENSOR bundles): "
                                          "receive them with recv_raw")
            if f.msg_id in (MSG_EXTENDED_SYS_STATE, MSG_ATTITUDE, MSG_DEBUG_VECT):
                if f.msg_id in parts:
                    raise LockstepClientError(f"tick bundle holds message id {f.msg_id} twice")
                parts[f.msg_id] = f
            elif f.msg_id != MSG_HEARTBEAT:
                extras.append(f)

    def _take_battery(self, time_us: int, extras) -> BatteryState | None:
        """Decode a BATTERY_STATUS among the bundle's extras (it becomes the latest); the latest."""
        for f in extras:
            if f.msg_id == MSG_BATTERY_STATUS:
                self.battery = decode_battery_status(f.payload, time_us)
        return self.battery

    def recv_time(self) -> int:
        """Next tick's time_usec only (no state decoding: for trivial clients and benches)."""
        odo, _, _ = self._next_bundle()
        return int.from_bytes(odo.payload[:8].ljust(8, b"\x00"), "little")

    def recv_state(self) -> TickState:
        """Next tick bundle, decoded exactly like ``lockstep_codec.quantise_state``."""
        odo, parts, extras = self._next_bundle()
        missing = [m for m in (MSG_EXTENDED_SYS_STATE, MSG_ATTITUDE, MSG_DEBUG_VECT) if m not in parts]
        if missing:
            raise LockstepClientError(f"tick bundle without message id(s) {missing} before ODOMETRY")
        t, odometry = decode_odometry(odo)
        name, t_rate, euler_rate = decode_debug_vect(parts[MSG_DEBUG_VECT])
        if name != EULER_RATE_NAME or t_rate != t:
            raise LockstepClientError(f"tick bundle of t={t} us has DEBUG_VECT {name!r} stamped {t_rate} us")
        state = vehicle_state_from_wire(t, odometry, decode_attitude(parts[MSG_ATTITUDE]), euler_rate,
                                        decode_landed(parts[MSG_EXTENDED_SYS_STATE]))
        return TickState(t, state, tuple(extras), self._take_battery(t, extras))

    def recv_vehicle(self) -> VehicleTick:
        """Next tick bundle as ``VehicleTick`` (no numpy; for the per-tick loop). Fast path: one
        recv that is exactly one well-formed bundle (the lockstep's steady state); anything else
        goes through the generic parser, which reports what is wrong."""
        if not self._frames and not self._parser.buffered:
            data = self._recv()
            fast = decode_vehicle_bundle(data)
            if fast is not None:
                t, o, (r, p, y), on_ground, extras = fast
                return VehicleTick(t, (o[0], -o[1], -o[2]), (o[7], -o[8], -o[9]), (r, -p, -y),
                                   (o[10], -o[11], -o[12]), on_ground, extras,
                                   self._take_battery(t, extras) if extras else self.battery)
            self._feed(data)
        odo, parts, extras = self._next_bundle()
        att = parts.get(MSG_ATTITUDE)
        if att is None or MSG_EXTENDED_SYS_STATE not in parts:
            raise LockstepClientError("tick bundle without ATTITUDE or EXTENDED_SYS_STATE before ODOMETRY")
        t, o = decode_odometry(odo)
        r, p, y = decode_attitude(att)
        # NED/FRD -> W/FLU: F = diag(1, -1, -1) on vectors; roll kept, pitch and yaw negated
        return VehicleTick(t, (o[0], -o[1], -o[2]), (o[7], -o[8], -o[9]), (r, -p, -y), (o[10], -o[11], -o[12]),
                           decode_landed(parts[MSG_EXTENDED_SYS_STATE]), tuple(extras), self._take_battery(t, extras))

    def recv_raw(self) -> RawVehicleTick:
        """Next raw-feed tick bundle (module docstring). Fast path: one recv that is exactly one
        well-formed raw bundle; anything else goes through the generic parser, which reports
        what is wrong."""
        if not self._frames and not self._parser.buffered:
            data = self._recv()
            fast = decode_raw_bundle(data, self.instance)
            if fast is not None:
                sensors, truth, extras = fast
                t = sensors.time_us
                return RawVehicleTick(t, sensors, truth, extras,
                                      self._take_battery(t, extras) if extras else self.battery)
            self._feed(data)
        frames = []
        while True:
            f = self._next_frame()
            if f.msg_id == MSG_ODOMETRY:
                raise LockstepClientError("the simulator sends the state feed (ODOMETRY bundles): receive them "
                                          "with recv_vehicle")
            if f.msg_id != MSG_HEARTBEAT:
                frames.append(f)
            if f.msg_id == MSG_HIL_SENSOR:
                break
        try:
            sensors, truth, extras = assemble_raw_bundle(frames, self.instance)
        except ValueError as err:
            raise LockstepClientError(str(err)) from None
        return RawVehicleTick(sensors.time_us, sensors, truth, extras, self._take_battery(sensors.time_us, extras))

    # ------------------------------------------------------------------ send

    def _next_seq(self) -> int:
        s = self._seq
        self._seq = (s + 1) & 0xFF
        return s

    def send_raw(self, data: bytes) -> None:
        try:
            self._sock.sendall(data)
        except (BlockingIOError, socket.timeout):
            raise LockstepClientError(f"the simulator took no data for {self.recv_timeout_s} s") from None
        except OSError as err:
            raise LockstepClientError(f"lockstep link failed on send: {err.strerror or err}") from None

    def send_actuators(self, time_us: int, controls: np.ndarray | tuple[float, ...], armed: bool = True,
                       lockstep: bool = True) -> None:
        """HIL_ACTUATOR_CONTROLS answering tick ``time_us`` with 6 controls (README for units)."""
        self.send_raw(actuator_frame(time_us, controls, self._next_seq(), self.sysid, armed, lockstep))

    def next_seq(self) -> int:
        """Take the next outgoing sequence number (for callers building their own frames)."""
        return self._next_seq()
