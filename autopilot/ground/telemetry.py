"""The ground link's telemetry: one vehicle snapshot -> the MAVLink messages a multicopter sends
(pure; the table with frames, sources and rates is autopilot/GROUND_LINK.md "Telemetry").

Every position-bearing message is made from the same snapshot by the same conversions, so they
agree to their wire precision:
  * W (x North, y West, z Up) -> NED: (x, -y, -z); -> geodetic: flat earth about the W origin
    (``GeoHome``; the ground link's ``--home-lat/--home-lon/--home-alt``):
        lat = lat0 + deg(x / R),  lon = lon0 + deg(-y / (R cos lat0)),  alt AMSL = alt0 + z;
  * home (HOME_POSITION, GLOBAL_POSITION_INT.relative_alt, ALTITUDE.altitude_relative) is the
    flight manager's: where the vehicle armed, before the first arming where it rests;
  * attitude: ATTITUDE's (roll, pitch, yaw) in NED/FRD are (r, -p, -y) of W's Euler angles;
    ATTITUDE_QUATERNION is the ZYX quaternion of those three angles.
Time stamps are sim time (time_boot_ms / time_usec since the simulator started).
On the raw feed (the snapshot carries ``estimator``) the pose is the navigator's estimate;
GPS_RAW_INT is the GPS sensor's latest fix, ESTIMATOR_STATUS and SYS_STATUS's sensor health
come from the estimator (autopilot/ground/estimator_report.py); the state feed has neither
(no ESTIMATOR_STATUS is sent).
"""
from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.ground.estimator_report import (ESTIMATOR_SENSORS, estimator_status_fields, gps_raw_fields,
                                               sensor_health)
from autopilot.mission.nav_plan import GeoHome
from contracts.geodesy import geodetic  # noqa: F401 (re-exported)
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.modes import FlightMode, heartbeat

Vec3 = tuple[float, float, float]


class Snapshot(NamedTuple):
    """What the flight loop publishes each tick (W frame, z up; sim time)."""

    time_us: int
    pos_w_m: Vec3
    vel_w_mps: Vec3
    euler_rad: Vec3
    omega_b_rps: Vec3
    on_ground: bool
    armed: bool
    mode: FlightMode
    mission_t_s: float
    margin_frac: Vec3
    error_m: Vec3
    events: tuple[int, int, int]
    bus_tx: int
    bus_rx: int
    ticks: int
    violations: tuple[int, int, int]
    flying_mission: bool
    link_ok: bool = True
    failsafe_critical: bool = False                           # a failsafe acts or a breach is current
    fence_status: tuple[int, int, int, int] | None = None     # FENCE_STATUS fields; None: no fence
    envelope_breaches: int = 0                                # envelope-breach episodes
    home_w_m: Vec3 | None = None                              # where the vehicle armed (or rests)
    throttle_frac: float = 0.0                                # mean rotor command (rotor plant) [0, 1]
    battery: object | None = None                             # contracts BatteryState, None: no battery
    arm_block: str | None = None                              # a failsafe's reason not to arm (battery)
    battery_level: int = 0                                    # failsafes: 0 ok, 1 low, 2 critical, 3 emergency
    gps_fix: object | None = None      # raw feed: the latest HIL_GPS fix (contracts GpsFix); None: the state feed
    estimator: object | None = None    # raw feed: navigator.EstimatorStatus; None: the state feed (no estimator)


class GpsModel(NamedTuple):
    """The position sensor the scenario's noise model describes (1-sigma)."""

    position_std_m: float = 0.0
    velocity_std_mps: float = 0.0
    noise: bool = False

    def fix(self) -> tuple[int, int, int, int, int, int, int]:
        """(fix_type, eph, epv, h_acc [mm], v_acc [mm], vel_acc [mm/s], satellites).
        Fix: RTK fixed below 5 cm, DGPS below 50 cm, else 3D (GPS_FIX_TYPE); eph/epv: the 1-sigma
        accuracy in cm (PX4's eph/epv convention before HDOP); accuracies at least 1 mm (the
        float32 wire); satellites: a fixed 20, the simulator models no constellation."""
        sd = self.position_std_m if self.noise else 0.0
        vd = self.velocity_std_mps if self.noise else 0.0
        fix = M.GPS_FIX_TYPE_RTK_FIXED if sd < 0.05 else M.GPS_FIX_TYPE_DGPS if sd < 0.5 else M.GPS_FIX_TYPE_3D_FIX
        acc_mm = max(1, round(sd * 1000))
        return fix, max(1, round(sd * 100)), max(1, round(sd * 100)), acc_mm, acc_mm, max(1, round(vd * 1000)), 20


def quaternion_ned(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the ZYX rotation yaw -> pitch -> roll."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


class LinkFigures(NamedTuple):
    """What the link itself knows, for SYS_STATUS and NAMED_VALUE_INT."""

    dropped_frames: int = 0      # frames that did not parse or were read and dropped (flood)
    signing_dropped: int = 0
    load_permille: int = 0       # CPU share of the vehicle's process over the last second [0.1 %]
    prearm_ok: bool = False
    ground_contact: bool = True  # the plant has a ground (the paper plant has none)


def _home(s: Snapshot) -> Vec3:
    return s.home_w_m if s.home_w_m is not None else s.pos_w_m


def _battery_fields(s: Snapshot) -> tuple[int, int, int]:
    """SYS_STATUS (voltage [mV], current [cA], remaining [%]); unknown: UINT16_MAX, -1, -1."""
    b = s.battery
    if b is None:
        return 65535, -1, -1
    return (min(65534, int(round(b.voltage_v * 1000))), int(round(b.current_a * 100)),
            int(round(max(0.0, min(1.0, b.remaining_frac)) * 100)))


def messages(mid: int, s: Snapshot | None, origin: GeoHome, gps: GpsModel, link: LinkFigures) -> list:
    """The message(s) of id ``mid`` for snapshot ``s`` (module rules); [] when there is nothing
    to say yet (no state from the simulator) or the message does not apply (no fence)."""
    cls = M.mavlink_map.get(mid)
    return [cls(*a) for a in fields(mid, s, origin, gps, link)] if cls is not None else []


_NVF_NAMES = (b"T_MIS", b"MRG_X", b"MRG_Y", b"MRG_Z", b"ERR_X", b"ERR_Y", b"ERR_Z")
_NVI_NAMES = (b"EV_R", b"EV_P", b"EV_Y", b"NB_TX", b"NB_RX", b"TICKS", b"VIOL_X", b"VIOL_Y", b"VIOL_Z",
              b"ENV_BRK", b"SIG_DROP")
_HEARTBEAT = M.MAVLink_heartbeat_message.fieldnames


def fields(mid: int, s: Snapshot | None, origin: GeoHome, gps: GpsModel, link: LinkFigures) -> list[tuple]:
    """``messages`` as the constructor arguments of message ``mid``'s pymavlink class, one
    tuple per message (the ground link packs them without building the objects:
    autopilot/ground/fast_frames.py)."""
    if mid == M.MAVLINK_MSG_ID_HEARTBEAT:
        hb = heartbeat(bool(s and s.armed), s.mode if s else FlightMode.READY,
                       faulted=bool(s and (not s.link_ok or s.failsafe_critical)), booting=s is None)
        return [tuple(getattr(hb, n) for n in _HEARTBEAT)]
    if s is None:
        return []
    t_ms = (s.time_us // 1000) & 0xFFFFFFFF
    x, y, z = s.pos_w_m
    vx, vy, vz = s.vel_w_mps
    home = _home(s)
    if mid == M.MAVLINK_MSG_ID_ATTITUDE:
        r, p, yw = s.euler_rad
        wx, wy, wz = s.omega_b_rps
        return [(t_ms, r, -p, -yw, wx, -wy, -wz)]
    if mid == M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
        r, p, yw = s.euler_rad
        wx, wy, wz = s.omega_b_rps
        return [(t_ms, *quaternion_ned(r, -p, -yw), wx, -wy, -wz, [0.0] * 4)]
    if mid == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
        return [(t_ms, x, -y, -z, vx, -vy, -vz)]
    if mid == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        lat, lon, alt = geodetic(origin, s.pos_w_m)
        hdg = int(round(math.degrees(-s.euler_rad[2]) % 360.0 * 100)) % 36000
        return [(t_ms, lat, lon, alt, int(round((z - home[2]) * 1000)), int(round(vx * 100)), int(round(-vy * 100)),
                 int(round(-vz * 100)), hdg)]
    if mid == M.MAVLINK_MSG_ID_GPS_RAW_INT:
        if s.estimator is not None:   # the raw feed: the sensor, not the estimate
            return [gps_raw_fields(s.gps_fix)] if s.gps_fix is not None else []
        lat, lon, alt = geodetic(origin, s.pos_w_m)
        fix, eph, epv, h_acc, v_acc, vel_acc, sats = gps.fix()
        gs = math.hypot(vx, vy)
        cog = int(round(math.degrees(math.atan2(-vy, vx)) % 360.0 * 100)) % 36000 if gs > 0.05 else 65535
        return [(s.time_us, fix, lat, lon, alt, eph, epv, int(round(gs * 100)), cog, sats, alt, h_acc, v_acc, vel_acc,
                 0, 0)]
    if mid == M.MAVLINK_MSG_ID_HOME_POSITION:
        lat, lon, alt = geodetic(origin, home)
        return [(lat, lon, alt, home[0], -home[1], -home[2], [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, s.time_us)]
    if mid == M.MAVLINK_MSG_ID_VFR_HUD:
        # no airspeed sensor and no wind estimate: airspeed reported = ground speed (as PX4 without one)
        gs = math.hypot(vx, vy)
        hdg = int(round(math.degrees(-s.euler_rad[2]) % 360.0)) % 360
        return [(gs, gs, hdg, int(round(100 * max(0.0, min(1.0, s.throttle_frac)))), origin.alt_m + z, vz)]
    if mid == M.MAVLINK_MSG_ID_ALTITUDE:
        amsl = origin.alt_m + z
        terrain = z if link.ground_contact else math.nan   # the rigid plant's ground is z = 0
        return [(s.time_us, amsl, amsl, z, z - home[2], terrain, terrain)]
    if mid == M.MAVLINK_MSG_ID_SYS_STATUS:
        present = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_GPS
                   | M.MAV_SYS_STATUS_PREARM_CHECK)
        healthy = present if s.link_ok else M.MAV_SYS_STATUS_PREARM_CHECK
        if s.fence_status is not None:
            present |= M.MAV_SYS_STATUS_GEOFENCE
            if not s.fence_status[0]:
                healthy |= M.MAV_SYS_STATUS_GEOFENCE
        if s.battery is not None:
            present |= M.MAV_SYS_STATUS_SENSOR_BATTERY
            if getattr(s.battery, "healthy", True):
                healthy |= M.MAV_SYS_STATUS_SENSOR_BATTERY
        if s.estimator is not None:   # the raw feed: the estimator's sensors, healthy by its checks
            present |= ESTIMATOR_SENSORS
            if s.link_ok:
                healthy = (healthy & ~ESTIMATOR_SENSORS) | sensor_health(s.estimator)
        if not link.prearm_ok:
            healthy &= ~M.MAV_SYS_STATUS_PREARM_CHECK
        mv, ca, pct = _battery_fields(s)
        return [(present, present, healthy, min(1000, link.load_permille), mv, ca, pct, 0,
                 min(link.dropped_frames, 65535), 0, 0, 0, 0)]
    if mid == M.MAVLINK_MSG_ID_BATTERY_STATUS:
        b = s.battery
        if b is None:
            return []
        mv, ca, pct = _battery_fields(s)
        cells = [mv] + [65535] * 9
        charge = (M.MAV_BATTERY_CHARGE_STATE_OK, M.MAV_BATTERY_CHARGE_STATE_LOW, M.MAV_BATTERY_CHARGE_STATE_CRITICAL,
                  M.MAV_BATTERY_CHARGE_STATE_EMERGENCY)[max(0, min(3, s.battery_level))]
        faults = (M.MAV_BATTERY_FAULT_DEEP_DISCHARGE if b.deep_discharge else 0) | (
            M.MAV_BATTERY_FAULT_OVER_CURRENT if b.power_limited else 0)
        return [(0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 32767, cells, ca, int(round(b.consumed_mah)),
                 int(round(b.energy_consumed_j / 100)), pct, 0, charge, [0, 0, 0, 0], 0, faults)]
    if mid == M.MAVLINK_MSG_ID_ESTIMATOR_STATUS:
        return [estimator_status_fields(s.time_us, s.estimator)] if s.estimator is not None else []
    if mid == M.MAVLINK_MSG_ID_FENCE_STATUS:
        if s.fence_status is None:
            return []
        st, count, kind, t = s.fence_status
        return [(st, count, kind, t, M.FENCE_MITIGATE_NONE)]
    if mid == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
        if s.on_ground:
            landed = M.MAV_LANDED_STATE_ON_GROUND
        elif s.mode is FlightMode.TAKEOFF or (s.flying_mission and s.mission_t_s < 0.0 and vz > 0.05):
            landed = M.MAV_LANDED_STATE_TAKEOFF
        elif s.mode in (FlightMode.LAND, FlightMode.RTL) and vz < -0.05:
            landed = M.MAV_LANDED_STATE_LANDING
        else:
            landed = M.MAV_LANDED_STATE_IN_AIR
        return [(M.MAV_VTOL_STATE_UNDEFINED, landed)]   # not a VTOL
    if mid == M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
        values = (s.mission_t_s, *s.margin_frac, *s.error_m)   # T_MIS, MRG_X..Z, ERR_X..Z
        return [(t_ms, n, v) for n, v in zip(_NVF_NAMES, values)]
    if mid == M.MAVLINK_MSG_ID_NAMED_VALUE_INT:
        values = (*s.events, s.bus_tx, s.bus_rx, s.ticks, *s.violations, s.envelope_breaches, link.signing_dropped)
        return [(t_ms, n, int(v) & 0x7FFFFFFF) for n, v in zip(_NVI_NAMES, values)]
    return []
