"""The one module converting between FleetState (world ENU z-up / body FLU) and the lockstep
wire (MAVLink 2, NED / FRD, float32). The contract is written out in simulator/README.md.

Frames
  * world W of FleetState: x East, y North, z Up (ENU; the paper's z-up frame, controller-spec
    §1.1, with x taken as East as in ROS REP-103 and PX4's Gazebo bridge);
  * body B of FleetState: x Forward, y Left, z Up (FLU);
  * wire: local NED (x North, y East, z Down) and body FRD (x Forward, y Right, z Down).
  Conversions (all exact sign flips / swaps except the quaternion):
    pos_ned = (y_enu, x_enu, -z_enu), vel likewise, omega_frd = (wx, -wy, -wz),
    q_ned_frd = q(ENU->NED) * q_enu_flu * q(FLU->FRD) = s*(w+z, x+y, x-y, w-z), s = sqrt(1/2),
    and back q_enu_flu = s*(W+Z, X+Y, X-Y, W-Z) (the same form: the map is an involution up
    to rounding).

Per tick k the simulator sends vehicle i one *tick bundle*: EXTENDED_SYS_STATE (landed state)
then ODOMETRY (time_usec = t_k). ODOMETRY closes the bundle. The autopilot answers with
HIL_ACTUATOR_CONTROLS (time_usec = t_k, flags bit 0 = lockstep).

Quantisation: every wire field is float32. ``quantise_state`` / ``quantise_actuators`` apply
exactly the arithmetic of encode + decode (the frame flip in float64, rounding to float32,
the flip back, Euler angles and Euler rates recomputed from the decoded quaternion and body
rate with scalar ``math``), so an in-process run can feed its controllers bit-for-bit what a
SITL autopilot decodes off the wire. Euler angles are derived, not sent: roll, pitch, yaw are
the Z-Y-X angles of the decoded quaternion (yaw wrapped to (-pi, pi]), and
d/dt(roll, pitch, yaw) = T(Theta) omega_b (controller-spec §1.1). The decoded quaternion is
not renormalised (|q| - 1 is of order 1e-7).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from simulator.fleet_state import ActuatorMode, FleetState
from simulator.mavlink_frame import Frame, encode_frame

# Message ids (pymavlink 2.4.50 common.xml).
MSG_HEARTBEAT = 0
MSG_HIL_ACTUATOR_CONTROLS = 93
MSG_EXTENDED_SYS_STATE = 245
MSG_NAMED_VALUE_INT = 252
MSG_ODOMETRY = 331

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
LOCKSTEP_PROTOCOL_VERSION = 1
N_ACTUATORS = 6

_S = math.sqrt(0.5)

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
_ESS = struct.Struct("<BB")  # vtol_state, landed_state
_HEARTBEAT = struct.Struct("<IBBBBB")  # custom_mode, type, autopilot, base_mode, system_status, version
_NVI = struct.Struct("<Ii10s")  # time_boot_ms, value, name


# ----------------------------------------------------------------------------- frames

def ned_wire_values(state: FleetState) -> np.ndarray:
    """(N, 13) float32 of the ODOMETRY float fields: pos NED, q FRD->NED, vel NED, omega FRD."""
    p, v, q, w = state.pos_w_m, state.vel_w_mps, state.quat_wb, state.omega_b_rps
    out = np.empty((state.n_vehicles, 13), dtype=np.float64)
    out[:, 0], out[:, 1], out[:, 2] = p[:, 1], p[:, 0], -p[:, 2]
    qw, qx, qy, qz = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    out[:, 3] = _S * (qw + qz)
    out[:, 4] = _S * (qx + qy)
    out[:, 5] = _S * (qx - qy)
    out[:, 6] = _S * (qw - qz)
    out[:, 7], out[:, 8], out[:, 9] = v[:, 1], v[:, 0], -v[:, 2]
    out[:, 10], out[:, 11], out[:, 12] = w[:, 0], -w[:, 1], -w[:, 2]
    return out.astype("<f4")


def odometry_payload(time_us: int, wire_row: np.ndarray) -> bytes:
    """ODOMETRY payload from one row of ``ned_wire_values`` (float32[13])."""
    return struct.pack("<Q", time_us) + wire_row.tobytes() + _ODOM_TAIL


def tick_bundle(state: FleetState, wire: np.ndarray, i: int, seq: int) -> tuple[bytes, int]:
    """EXTENDED_SYS_STATE + ODOMETRY frames for vehicle i (sysid i+1); returns (bytes, next seq)."""
    landed = MAV_LANDED_STATE_ON_GROUND if state.on_ground[i] else MAV_LANDED_STATE_IN_AIR
    sysid = i + 1
    ess = encode_frame(MSG_EXTENDED_SYS_STATE, _ESS.pack(0, landed), seq, sysid, SIM_COMPID)
    odo = encode_frame(MSG_ODOMETRY, odometry_payload(state.time_us, wire[i]), seq + 1, sysid, SIM_COMPID)
    return ess + odo, (seq + 2) & 0xFF


def heartbeat_frame(seq: int, sysid: int, compid: int, mav_type: int, autopilot: int,
                    base_mode: int = 0) -> bytes:
    return encode_frame(MSG_HEARTBEAT, _HEARTBEAT.pack(0, mav_type, autopilot, base_mode,
                                                       MAV_STATE_ACTIVE, 3), seq, sysid, compid)


def named_value_int_frame(seq: int, sysid: int, compid: int, name: str, value: int) -> bytes:
    raw = name.encode("ascii")
    if len(raw) > 10:
        raise ValueError(f"NAMED_VALUE_INT name {name!r} longer than 10 characters")
    return encode_frame(MSG_NAMED_VALUE_INT, _NVI.pack(0, value, raw), seq, sysid, compid)


def announcement_frames(sysid: int, actuator_mode: ActuatorMode, dt_us: int, n_vehicles: int) -> bytes:
    """Connect-time announcement (simulator -> autopilot), in this order: HEARTBEAT, then
    NAMED_VALUE_INT LS_VER, ACT_MODE (0 rotor / 1 channel), SIM_DT_US, N_VEH. Seq 0..4."""
    frames = [heartbeat_frame(0, sysid, SIM_COMPID, MAV_TYPE_GENERIC, MAV_AUTOPILOT_INVALID)]
    for k, (name, value) in enumerate((("LS_VER", LOCKSTEP_PROTOCOL_VERSION),
                                       ("ACT_MODE", ACT_MODE_CODE[actuator_mode]),
                                       ("SIM_DT_US", dt_us), ("N_VEH", n_vehicles))):
        frames.append(named_value_int_frame(k + 1, sysid, SIM_COMPID, name, value))
    return b"".join(frames)


def actuator_frame(time_us: int, controls: np.ndarray | tuple[float, ...], seq: int, sysid: int,
                   armed: bool = True, lockstep: bool = True) -> bytes:
    """HIL_ACTUATOR_CONTROLS answering tick ``time_us``; controls[0..5] as given, 6..15 zero."""
    c = np.asarray(controls, dtype=np.float64)
    if c.shape != (N_ACTUATORS,):
        raise ValueError(f"expected {N_ACTUATORS} actuator values, got shape {c.shape}")
    payload = (struct.pack("<QQ", time_us, HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if lockstep else 0)
               + c.astype("<f4").tobytes() + _ACT_ZERO_TAIL
               + bytes((MAV_MODE_FLAG_SAFETY_ARMED if armed else 0,)))
    return encode_frame(MSG_HIL_ACTUATOR_CONTROLS, payload, seq, sysid, AUTOPILOT_COMPID)


# ----------------------------------------------------------------------------- decoding

@dataclass(frozen=True)
class ActuatorAnswer:
    """Decoded HIL_ACTUATOR_CONTROLS. controls: the first 6 of controls[16] (float32 values)."""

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
    t, flags, *ctl = _ACT.unpack(frame.padded(_ACT.size))
    mode = ctl.pop()
    return ActuatorAnswer(t, tuple(ctl[:N_ACTUATORS]), mode, flags)


def decode_odometry(frame: Frame) -> tuple[int, tuple[float, ...]]:
    """(time_usec, the 13 float fields as Python floats) of an ODOMETRY frame."""
    vals = _ODOM_HEAD.unpack(frame.padded(ODOMETRY_LEN)[:_ODOM_HEAD.size])
    return vals[0], vals[1:14]


def decode_landed(frame: Frame) -> bool:
    """True when EXTENDED_SYS_STATE says MAV_LANDED_STATE_ON_GROUND."""
    return _ESS.unpack(frame.padded(_ESS.size))[1] == MAV_LANDED_STATE_ON_GROUND


def decode_named_value_int(frame: Frame) -> tuple[str, int]:
    _, value, name = _NVI.unpack(frame.padded(_NVI.size))
    return name.rstrip(b"\x00").decode("ascii", "replace"), value


def state_row_from_wire(wire: tuple[float, ...]) -> tuple[tuple[float, ...], ...]:
    """World ENU / body FLU row from the 13 wire floats: (pos, vel, euler, quat, omega, euler_rate).

    Scalar ``math`` only, so every caller (client, quantise_state) gets identical bits."""
    xn, ye, zd, qw_, qx_, qy_, qz_, vn, ve, vd, p, q, r = wire
    pos = (ye, xn, -zd)
    vel = (ve, vn, -vd)
    w = _S * (qw_ + qz_)
    x = _S * (qx_ + qy_)
    y = _S * (qx_ - qy_)
    z = _S * (qw_ - qz_)
    omega = (p, -q, -r)
    # Z-Y-X Euler angles of R(q) (controller-spec §1.1), scale-invariant in |q|.
    n2 = w * w + x * x + y * y + z * z
    roll = math.atan2(2.0 * (w * x + y * z), w * w - x * x - y * y + z * z)
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x) / n2)))
    yaw = math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)
    # Euler rates = T(Theta) omega_b (controller-spec §1.1).
    sr, cr = math.sin(roll), math.cos(roll)
    tp, cp = math.tan(pitch), math.cos(pitch)
    wx, wy, wz = omega
    rates = (wx + sr * tp * wy + cr * tp * wz, cr * wy - sr * wz, (sr * wy + cr * wz) / cp)
    return pos, vel, (roll, pitch, yaw), (w, x, y, z), omega, rates


def fleet_state_from_rows(time_us: int, rows: list[tuple[tuple[float, ...], ...]],
                          on_ground: list[bool]) -> FleetState:
    """Assemble a FleetState from ``state_row_from_wire`` rows (one per vehicle)."""
    cols = list(zip(*rows))
    return FleetState(time_us=time_us,
                      pos_w_m=np.array(cols[0], dtype=np.float64),
                      vel_w_mps=np.array(cols[1], dtype=np.float64),
                      euler_rad=np.array(cols[2], dtype=np.float64),
                      quat_wb=np.array(cols[3], dtype=np.float64),
                      omega_b_rps=np.array(cols[4], dtype=np.float64),
                      euler_rate_rps=np.array(cols[5], dtype=np.float64),
                      on_ground=np.array(on_ground, dtype=bool))


# ----------------------------------------------------------------------------- quantisation

def quantise_state(state: FleetState) -> FleetState:
    """Exactly the FleetState an autopilot decodes off the wire for ``state`` (see module doc)."""
    wire = ned_wire_values(state).tolist()  # float32 -> Python float is exact
    rows = [state_row_from_wire(tuple(r)) for r in wire]
    return fleet_state_from_rows(state.time_us, rows, [bool(g) for g in state.on_ground])


def quantise_actuators(actuators: np.ndarray) -> np.ndarray:
    """(N, 6) actuator array as the simulator decodes it: each value rounded to float32."""
    return np.asarray(actuators, dtype=np.float64).astype(np.float32).astype(np.float64)
