"""The one module converting between FleetState (world W z-up / body FLU) and the lockstep
wire (MAVLink 2, NED / FRD, float32). The contract is written out in contracts/LOCKSTEP.md.

Frames: the conventions of ``contracts.rotation`` (the project's one documented place). W is
x North, y West, z Up; B is FLU; ``F = diag(1, -1, -1)`` maps W -> NED and FLU -> FRD, so
every conversion is an exact sign flip (no rounding):
    pos_ned = F pos_w,  vel_ned = F vel_w,  omega_frd = F omega_flu,
    q_ned_frd = (w, x, -y, -z) of q_w_flu = (w, x, y, z).

Per tick k the simulator sends vehicle i one *tick bundle*, in this order:
EXTENDED_SYS_STATE (landed state), ATTITUDE (Euler angles), DEBUG_VECT "EUL_RATE" (Euler
rates), [DEBUG_FLOAT_ARRAY "BUS_SEQ"], [BATTERY_STATUS every 100 ms of sim time,
``contracts.battery_state``], ODOMETRY (time_usec = t_k: position, quaternion, velocity, body
rates). ODOMETRY closes the bundle (the state feed, SENS_FEED 0; the raw feed's bundle, closed
by HIL_SENSOR, is ``contracts.raw_bundle``'s). The autopilot answers HIL_ACTUATOR_CONTROLS
(time_usec = t_k, flags bit 0 = lockstep). Euler angles and rates are sent, not derived from the quaternion, because their
meaning is the plant's (the paper plant integrates x_{q1} directly and its Euler rate is
x_{q2} + f_{q1}, not T(Theta) omega).

Quantisation: every wire field is float32 and every frame conversion is a sign flip, which
commutes exactly with round-to-nearest-even. So ``quantise_state`` is each field rounded to
float32 (``on_ground`` and ``time_us`` pass through), and it equals, bit for bit, what
``LockstepClient.recv_state`` decodes; ``quantise_actuators`` is the same for the controls.
"""
from __future__ import annotations

import functools
import struct
from typing import NamedTuple

import numpy as np

from contracts.battery_state import BATTERY_STATUS_LEN, BATTERY_STATUS_PERIOD_US, MSG_BATTERY_STATUS
from contracts.fleet_state import ActuatorMode, FleetState
from contracts.mavlink_frame import (CRC_EXTRA, CRC_LEN, HEADER_LEN, MAGIC_V2, Frame, clean_frames, encode_frame,
                                     frame_crc)
from contracts.rotation import euler_w_to_ned, quat_w_to_ned, vec_flu_to_frd, vec_w_to_ned

# Message ids (pymavlink 2.4.50 common.xml).
MSG_HEARTBEAT = 0
MSG_ATTITUDE = 30
MSG_DEBUG_VECT = 250
MSG_HIL_ACTUATOR_CONTROLS = 93
MSG_EXTENDED_SYS_STATE = 245
MSG_NAMED_VALUE_INT = 252
MSG_ODOMETRY = 331
MSG_DEBUG_FLOAT_ARRAY = 350

MAV_FRAME_LOCAL_NED = 1
MAV_LANDED_STATE_ON_GROUND = 1
MAV_LANDED_STATE_IN_AIR = 2
MAV_MODE_FLAG_SAFETY_ARMED = 128
HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP = 1
MAV_TYPE_GENERIC = 0
MAV_TYPE_HEXAROTOR = 13
MAV_AUTOPILOT_GENERIC = 0
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
SIM_COMPID = 25  # MAV_COMP_ID_USER1: the simulator's component id on the lockstep link
AUTOPILOT_COMPID = 1

ACT_MODE_CODE: dict[str, int] = {"rotor": 0, "channel": 1}
# 2: the physics step and the exchange period announced apart; 3: BATTERY_STATUS in the bundle
# and BAT_PER_US in the announcement; 4: SENS_FEED in the announcement and the raw feed's bundle
LOCKSTEP_PROTOCOL_VERSION = 4
#: SENS_FEED codes of the announcement: the feed the simulator sends (contracts/LOCKSTEP.md)
SENSOR_FEED_CODE: dict[str, int] = {"state": 0, "raw": 1}
N_ACTUATORS = 6

# Payload layouts in MAVLink 2 wire order (fields sorted by type size).
_ODOM_HEAD = struct.Struct("<Q13f")  # time_usec, x y z, q[4], vx vy vz, rollspeed pitchspeed yawspeed
_ODOM_TAIL_FMT = struct.Struct("<21f21fBBBBb")  # covariances, frame_id, child_frame_id, reset, estimator, quality
ODOMETRY_LEN = _ODOM_HEAD.size + _ODOM_TAIL_FMT.size  # 232
_NAN = float("nan")
# Covariance unknown: first element NaN (common.xml). frame_id = child_frame_id = LOCAL_NED:
# pose in local NED, velocity (twist) in local NED; the angular rates are body FRD.
_ODOM_TAIL = _ODOM_TAIL_FMT.pack(*([_NAN] + [0.0] * 20), *([_NAN] + [0.0] * 20),
                                 MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_NED, 0, 0, 0)
_ACT = struct.Struct("<QQ16fB")  # time_usec, flags, controls[16], mode
_ACT_ZERO_TAIL = bytes(4 * (16 - N_ACTUATORS))
_ACT_HEAD = struct.Struct("<QQ")  # time_usec, flags
_ACT_CTL = struct.Struct(f"<{N_ACTUATORS}f")  # controls[0..5]: struct's float32 = numpy's astype("<f4")
_ESS = struct.Struct("<BB")  # vtol_state, landed_state
_ATT = struct.Struct("<I6f")  # time_boot_ms, roll pitch yaw, rollspeed pitchspeed yawspeed
_DVEC = struct.Struct("<Q3f10s")  # time_usec, x y z, name
EULER_RATE_NAME = "EUL_RATE"
_F = (1.0, -1.0, -1.0)
_WIRE_SIGNS = np.array(_F + (1.0, 1.0, -1.0, -1.0) + _F + _F + _F + _F)
_EUL_RATE_RAW = EULER_RATE_NAME.encode("ascii").ljust(10, b"\x00")
_HEARTBEAT = struct.Struct("<IBBBBB")  # custom_mode, type, autopilot, base_mode, system_status, version
_NVI = struct.Struct("<Ii10s")  # time_boot_ms, value, name
_DFA = struct.Struct("<QH10s58f")  # time_usec, array_id, name, data[58] (extension)
_DFA_HEAD = struct.Struct("<QH10s")

# Fleet-bus relay (contracts/LOCKSTEP.md "Neighbour-bus relay"): each autopilot puts
# NAMED_VALUE_INT "BUS_SEQ" = its last published Zenoh sequence number right before its
# HIL_ACTUATOR_CONTROLS; the simulator sends every vehicle, in the next tick bundle and before
# ODOMETRY, DEBUG_FLOAT_ARRAY "BUS_SEQ" whose data[m] is vehicle m's (sysid m + 1) number.
BUS_SEQ_NAME = "BUS_SEQ"
_BUS_SEQ_RAW = BUS_SEQ_NAME.encode("ascii").ljust(10, b"\x00")
BUS_RELAY_MAX_VEHICLES = 58
BUS_SEQ_MAX = 1 << 24  # float32 carries every integer below 2^24 exactly

# What the simulator's bundle encoder (simulator/bundle_encoder.py) lays out: full payload sizes
# and the constant bytes of the layouts above.
BUNDLE_PAYLOAD_LEN = {MSG_EXTENDED_SYS_STATE: _ESS.size, MSG_ATTITUDE: _ATT.size, MSG_DEBUG_VECT: _DVEC.size,
                      MSG_DEBUG_FLOAT_ARRAY: _DFA.size, MSG_BATTERY_STATUS: BATTERY_STATUS_LEN,
                      MSG_ODOMETRY: ODOMETRY_LEN}
EULER_RATE_NAME_RAW = _EUL_RATE_RAW
BUS_SEQ_NAME_RAW = _BUS_SEQ_RAW
ODOMETRY_TAIL = _ODOM_TAIL  # covariances unknown, frame ids, reset counter, estimator, quality



# ----------------------------------------------------------------------------- frames

def ned_wire_values(state: FleetState) -> np.ndarray:
    """(N, 19) float32 of the bundle's float fields, NED/FRD:
    [0:3] pos NED, [3:7] q FRD->NED, [7:10] vel NED, [10:13] omega FRD (ODOMETRY),
    [13:16] Euler angles of FRD in NED (ATTITUDE), [16:19] their rates (DEBUG_VECT EUL_RATE)."""
    # One concatenate and one multiply by the signs of F (exactly what rotation.vec_w_to_ned,
    # quat_w_to_ned, vec_flu_to_frd and euler_w_to_ned do, field by field; tested equal).
    out = np.concatenate((state.pos_w_m, state.quat_wb, state.vel_w_mps, state.omega_b_rps,
                          state.euler_rad, state.euler_rate_rps), axis=1) * _WIRE_SIGNS
    return out.astype("<f4")


@functools.lru_cache(maxsize=None)
def _floats(n: int) -> struct.Struct:
    return struct.Struct(f"<{n}f")


def decode_bus_seqs(frame: Frame, n_vehicles: int) -> tuple[int, tuple[int, ...]]:
    """(time_usec, the n sequence numbers) of a DEBUG_FLOAT_ARRAY "BUS_SEQ" frame."""
    n = min(n_vehicles, BUS_RELAY_MAX_VEHICLES)
    p = frame.payload
    need = _DFA_HEAD.size + 4 * n  # only the first n floats are read (zero-truncation undone for them)
    if len(p) < need:
        p += bytes(need - len(p))
    t, _, name = _DFA_HEAD.unpack_from(p)
    if name.rstrip(b"\x00") != _BUS_SEQ_RAW.rstrip(b"\x00"):
        raise ValueError(f"DEBUG_FLOAT_ARRAY {name!r} is not the bus relay")
    return t, tuple(map(int, _floats(n).unpack_from(p, _DFA_HEAD.size)))


def bus_relay_payload(time_us: int, bus_seqs: list[int]) -> bytes:
    """DEBUG_FLOAT_ARRAY "BUS_SEQ" payload (full length) of tick ``time_us``: data[m] is vehicle
    m's last published bus sequence number (the layout ``simulator/bundle_kernel.py`` writes)."""
    if len(bus_seqs) > BUS_RELAY_MAX_VEHICLES:
        raise ValueError(f"the bus relay carries at most {BUS_RELAY_MAX_VEHICLES} vehicles")
    return _DFA.pack(time_us, 0, _BUS_SEQ_RAW, *bus_seqs, *([0.0] * (BUS_RELAY_MAX_VEHICLES - len(bus_seqs))))


def bus_seq_frame(published_seq: int, seq: int, sysid: int) -> bytes:
    """NAMED_VALUE_INT "BUS_SEQ" (autopilot -> simulator), sent right before the answer."""
    if not 0 <= published_seq < BUS_SEQ_MAX:
        raise ValueError(f"bus sequence number {published_seq} outside [0, 2^24)")
    return named_value_int_frame(seq, sysid, AUTOPILOT_COMPID, BUS_SEQ_NAME, published_seq)


def heartbeat_frame(seq: int, sysid: int, compid: int, mav_type: int, autopilot: int,
                    base_mode: int = 0) -> bytes:
    return encode_frame(MSG_HEARTBEAT, _HEARTBEAT.pack(0, mav_type, autopilot, base_mode,
                                                       MAV_STATE_ACTIVE, 3), seq, sysid, compid)


def named_value_int_frame(seq: int, sysid: int, compid: int, name: str, value: int) -> bytes:
    raw = name.encode("ascii")
    if len(raw) > 10:
        raise ValueError(f"NAMED_VALUE_INT name {name!r} longer than 10 characters")
    return encode_frame(MSG_NAMED_VALUE_INT, _NVI.pack(0, value, raw), seq, sysid, compid)


#: frames of the connect-time announcement (seq 0 .. ANNOUNCEMENT_FRAMES - 1)
ANNOUNCEMENT_FRAMES = 8
#: the values BAT_PER_US may announce: no battery, or BATTERY_STATUS every 100 ms of sim time
BATTERY_PERIODS_US = (0, BATTERY_STATUS_PERIOD_US)


def announcement_frames(sysid: int, actuator_mode: ActuatorMode, physics_dt_us: int, exchange_dt_us: int,
                        n_vehicles: int, battery: bool = False, sensor_feed: str = "state") -> bytes:
    """Connect-time announcement (simulator -> autopilot), in this order: HEARTBEAT, then
    NAMED_VALUE_INT LS_VER, ACT_MODE (0 rotor / 1 channel), PHYS_DT_US (the physics step),
    XCHG_DT_US (the lockstep exchange period, a whole multiple of the step), N_VEH, BAT_PER_US
    (the BATTERY_STATUS period in sim time, 0 = the plant has no battery), SENS_FEED (0 state,
    1 raw). Seq 0..7."""
    if physics_dt_us <= 0 or exchange_dt_us <= 0 or exchange_dt_us % physics_dt_us:
        raise ValueError(f"exchange period {exchange_dt_us} us is not a whole multiple of the physics step "
                         f"{physics_dt_us} us")
    frames = [heartbeat_frame(0, sysid, SIM_COMPID, MAV_TYPE_GENERIC, MAV_AUTOPILOT_INVALID)]
    for k, (name, value) in enumerate((("LS_VER", LOCKSTEP_PROTOCOL_VERSION),
                                       ("ACT_MODE", ACT_MODE_CODE[actuator_mode]),
                                       ("PHYS_DT_US", physics_dt_us), ("XCHG_DT_US", exchange_dt_us),
                                       ("N_VEH", n_vehicles),
                                       ("BAT_PER_US", BATTERY_STATUS_PERIOD_US if battery else 0),
                                       ("SENS_FEED", SENSOR_FEED_CODE[sensor_feed]))):
        frames.append(named_value_int_frame(k + 1, sysid, SIM_COMPID, name, value))
    return b"".join(frames)


def actuator_frame(time_us: int, controls: np.ndarray | tuple[float, ...], seq: int, sysid: int,
                   armed: bool = True, lockstep: bool = True) -> bytes:
    """HIL_ACTUATOR_CONTROLS answering tick ``time_us``; controls[0..5] as given, 6..15 zero."""
    ctl = None
    if type(controls) is tuple and len(controls) == N_ACTUATORS:
        # per-tick fast path (the controller's tuple of floats); the same float32 rounding
        try:
            ctl = _ACT_CTL.pack(*controls)
        except (OverflowError, struct.error):  # |v| beyond float32 (numpy makes it inf), not floats
            ctl = None
    if ctl is None:
        c = np.asarray(controls, dtype=np.float64)
        if c.shape != (N_ACTUATORS,):
            raise ValueError(f"expected {N_ACTUATORS} actuator values, got shape {c.shape}")
        ctl = c.astype("<f4").tobytes()
    payload = (_ACT_HEAD.pack(time_us, HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if lockstep else 0)
               + ctl + _ACT_ZERO_TAIL + bytes((MAV_MODE_FLAG_SAFETY_ARMED if armed else 0,)))
    return encode_frame(MSG_HIL_ACTUATOR_CONTROLS, payload, seq, sysid, AUTOPILOT_COMPID)


# ----------------------------------------------------------------------------- decoding

class ActuatorAnswer(NamedTuple):
    """Decoded HIL_ACTUATOR_CONTROLS. controls: the first 6 of controls[16] (float32 values).
    (An immutable NamedTuple rather than a frozen dataclass: built per answer, N per exchange.)"""

    time_us: int
    controls: tuple[float, ...]
    mode: int
    flags: int

    @property
    def lockstep(self) -> bool:
        return bool(self.flags & HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP)

    @property
    def armed(self) -> bool:
        return bool(self.mode & MAV_MODE_FLAG_SAFETY_ARMED)


def decode_actuators(frame: Frame) -> ActuatorAnswer:
    v = _ACT.unpack(frame.padded(_ACT.size))  # time_usec, flags, controls[16], mode
    return ActuatorAnswer(v[0], v[2:2 + N_ACTUATORS], v[18], v[1])


_BUNDLE_HEAD = (MSG_EXTENDED_SYS_STATE, MSG_ATTITUDE, MSG_DEBUG_VECT)
#: the optional frames between the head and ODOMETRY, in this order
_BUNDLE_EXTRAS = ((), (MSG_DEBUG_FLOAT_ARRAY,), (MSG_BATTERY_STATUS,), (MSG_DEBUG_FLOAT_ARRAY, MSG_BATTERY_STATUS))


def decode_vehicle_bundle(data: bytes) -> tuple[int, tuple[float, ...], tuple[float, float, float], bool,
                                                 tuple[Frame, ...]] | None:
    """The autopilot's per-tick fast path: ``data`` exactly one clean tick bundle
    (EXTENDED_SYS_STATE, ATTITUDE, DEBUG_VECT, [DEBUG_FLOAT_ARRAY], [BATTERY_STATUS], ODOMETRY)
    -> (time_usec, ODOMETRY's 13 floats, ATTITUDE's roll pitch yaw, on ground, the
    DEBUG_FLOAT_ARRAY and BATTERY_STATUS frames as extras); anything else -> None, for the
    generic parser to report. The values are those of the per-frame decoders (the same structs)."""
    frames = clean_frames(data)
    if frames is None or not 4 <= len(frames) <= 6 or frames[-1].msg_id != MSG_ODOMETRY:
        return None
    ess, att, dvec, *extras, odo = frames
    if (ess.msg_id, att.msg_id, dvec.msg_id) != _BUNDLE_HEAD or tuple(f.msg_id for f in extras) not in _BUNDLE_EXTRAS:
        return None
    o = odo.payload
    if len(o) < ODOMETRY_LEN:
        o += bytes(ODOMETRY_LEN - len(o))
    a = att.payload
    if len(a) < _ATT.size:
        a += bytes(_ATT.size - len(a))
    vals = _ODOM_HEAD.unpack_from(o)
    on_ground = len(ess.payload) > 1 and ess.payload[1] == MAV_LANDED_STATE_ON_GROUND
    return vals[0], vals[1:14], _ATT.unpack_from(a)[1:4], on_ground, tuple(extras)


def decode_answer(data: bytes) -> tuple[int, int, int | None, ActuatorAnswer] | None:
    """The simulator's per-answer fast path: ``data`` exactly [NAMED_VALUE_INT "BUS_SEQ"] +
    HIL_ACTUATOR_CONTROLS, clean, one system id, consecutive sequence numbers -> (sysid, last
    frame seq, BUS_SEQ value or None, the answer); anything else -> None, for the generic
    parser and its reports. Values are those of ``decode_actuators`` (same struct); the frames
    are checked as ``clean_frames`` checks them, read in place (no Frame objects)."""
    n = len(data)
    end = _clean_frame_end(data, 0, n)
    if end < 0:
        return None
    bus_seq = None
    pos = 0
    if _msg_id_at(data, 0) == MSG_NAMED_VALUE_INT:
        _, bus_seq, name = _NVI.unpack(_padded(data[HEADER_LEN:end], _NVI.size))
        pos = end + CRC_LEN
        end = _clean_frame_end(data, pos, n)
        if (end < 0 or name != _BUS_SEQ_RAW or data[pos + 5] != data[5]
                or data[pos + 4] != (data[4] + 1) & 0xFF):
            return None
    if end + CRC_LEN != n or _msg_id_at(data, pos) != MSG_HIL_ACTUATOR_CONTROLS:
        return None
    v = _ACT.unpack(_padded(data[pos + HEADER_LEN:end], _ACT.size))  # time_usec, flags, controls[16], mode
    return data[pos + 5], data[pos + 4], bus_seq, ActuatorAnswer(v[0], v[2:2 + N_ACTUATORS], v[18], v[1])


def _msg_id_at(data: bytes, pos: int) -> int:
    return data[pos + 7] | (data[pos + 8] << 8) | (data[pos + 9] << 16)


def _clean_frame_end(data: bytes, pos: int, n: int) -> int:
    """The payload's end of the frame at data[pos:] if it is one ``clean_frames`` accepts (whole,
    unsigned, known id, CRC correct), else -1."""
    if n - pos < HEADER_LEN or data[pos] != MAGIC_V2 or data[pos + 2] != 0:
        return -1
    end = pos + HEADER_LEN + data[pos + 1]
    if end + CRC_LEN > n:
        return -1
    msg_id = _msg_id_at(data, pos)
    if msg_id not in CRC_EXTRA or frame_crc(data[pos + 1:end], msg_id) != data[end] | (data[end + 1] << 8):
        return -1
    return end


def _padded(payload: bytes, full_len: int) -> bytes:
    """``Frame.padded``: the payload restored to ``full_len`` bytes."""
    return payload + bytes(full_len - len(payload)) if len(payload) < full_len else payload[:full_len]


def decode_odometry(frame: Frame) -> tuple[int, tuple[float, ...]]:
    """(time_usec, the 13 float fields as Python floats) of an ODOMETRY frame."""
    vals = _ODOM_HEAD.unpack(frame.padded(ODOMETRY_LEN)[:_ODOM_HEAD.size])
    return vals[0], vals[1:14]


def decode_attitude(frame: Frame) -> tuple[float, float, float]:
    """Euler angles (roll, pitch, yaw) of FRD in NED [rad] from ATTITUDE."""
    return _ATT.unpack(frame.padded(_ATT.size))[1:4]


def decode_debug_vect(frame: Frame) -> tuple[str, int, tuple[float, float, float]]:
    """(name, time_usec, (x, y, z)) of DEBUG_VECT."""
    t, x, y, z, name = _DVEC.unpack(frame.padded(_DVEC.size))
    return name.rstrip(b"\x00").decode("ascii", "replace"), t, (x, y, z)


def decode_landed(frame: Frame) -> bool:
    """True when EXTENDED_SYS_STATE says MAV_LANDED_STATE_ON_GROUND."""
    return _ESS.unpack(frame.padded(_ESS.size))[1] == MAV_LANDED_STATE_ON_GROUND


def decode_named_value_int(frame: Frame) -> tuple[str, int]:
    _, value, name = _NVI.unpack(frame.padded(_NVI.size))
    return name.rstrip(b"\x00").decode("ascii", "replace"), value


def vehicle_state_from_wire(time_us: int, odometry: tuple[float, ...], euler_ned: tuple[float, ...],
                            euler_rate_ned: tuple[float, ...], on_ground: bool) -> FleetState:
    """One-row FleetState (W / FLU) from the decoded bundle fields (NED / FRD): sign flips only."""
    o = np.array(odometry, dtype=np.float64)
    return FleetState(time_us=time_us,
                      pos_w_m=vec_w_to_ned(o[0:3])[None, :],
                      vel_w_mps=vec_w_to_ned(o[7:10])[None, :],
                      euler_rad=euler_w_to_ned(np.array(euler_ned, dtype=np.float64))[None, :],
                      quat_wb=quat_w_to_ned(o[3:7])[None, :],
                      omega_b_rps=vec_flu_to_frd(o[10:13])[None, :],
                      euler_rate_rps=euler_w_to_ned(np.array(euler_rate_ned, dtype=np.float64))[None, :],
                      on_ground=np.array([on_ground], dtype=bool))


# ----------------------------------------------------------------------------- quantisation

def _f32(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).astype(np.float32).astype(np.float64)


def quantise_state(state: FleetState) -> FleetState:
    """Exactly the FleetState an autopilot decodes off the wire for ``state`` (module doc)."""
    return FleetState(time_us=state.time_us, pos_w_m=_f32(state.pos_w_m), vel_w_mps=_f32(state.vel_w_mps),
                      euler_rad=_f32(state.euler_rad), quat_wb=_f32(state.quat_wb),
                      omega_b_rps=_f32(state.omega_b_rps), euler_rate_rps=_f32(state.euler_rate_rps),
                      on_ground=np.asarray(state.on_ground, dtype=bool).copy())


def quantise_actuators(actuators: np.ndarray) -> np.ndarray:
    """(N, 6) actuator array as the simulator decodes it: each value rounded to float32."""
    return _f32(actuators)
