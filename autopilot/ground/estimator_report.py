"""What the ground link says of the raw feed's estimator and GPS (pure; GROUND_LINK.md "Telemetry"
and "Commands"): the fields of GPS_RAW_INT from the GPS fix, of ESTIMATOR_STATUS from the
navigator's ``EstimatorStatus``, SYS_STATUS's sensor health bits, and why the estimator does not
let the vehicle arm yet.

Health (SYS_STATUS present = enabled; healthy):
  * GPS: the horizontal position is aided (ESTIMATOR_POS_HORIZ_ABS) and no GPS check was
    rejected at the latest fusion (horizontal position, horizontal or vertical velocity);
  * 3D_MAG: no magnetometer or yaw check rejected;
  * ABSOLUTE_PRESSURE: the vertical position is aided (ESTIMATOR_POS_VERT_ABS: the barometer)
    and its check was not rejected;
  * AHRS: ESTIMATOR_ATTITUDE is set.
Arming (``arming_problem``): the attitude, the horizontal velocity and the horizontal and
vertical position must be valid (their ESTIMATOR_STATUS_FLAGS bits) and the 1-sigma horizontal
accuracy within COM_POS_FS_EPH, the limit the position-loss failsafe flies by, as PX4's preflight
check refuses arming without a valid position estimate. The refusal is ``NotReady``: waiting
fixes it (COMMAND_ACK TEMPORARILY_REJECTED, as PX4 answers an arm command its checks refuse).
"""
from __future__ import annotations

import math

from autopilot.ground.command_protocol import NotReady
from contracts.ground.dialect import mavlink2 as M

# PX4's innovation_fault_status bits (EstimatorStatus.innovation_fail_flags; the estimator's own
# names are autopilot/estimation/ekf_kernel.py REJECT_*)
REJECT_HOR_VEL = 1 << 0
REJECT_VER_VEL = 1 << 1
REJECT_HOR_POS = 1 << 2
REJECT_VER_POS = 1 << 3
REJECT_MAG = (1 << 4) | (1 << 5) | (1 << 6)
REJECT_YAW = 1 << 7
REJECT_GPS = REJECT_HOR_POS | REJECT_HOR_VEL | REJECT_VER_VEL

#: the sensors the raw feed's estimator fuses (SYS_STATUS present and enabled on the raw feed)
ESTIMATOR_SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                     | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_AHRS)

#: the reason to refuse arming while the navigator has not aligned (no snapshot is published yet)
NOT_ALIGNED = NotReady("estimator not ready: not aligned (it aligns at the first GPS fix, at rest)")

_REQUIRED = ((M.ESTIMATOR_ATTITUDE, "no attitude estimate"),
             (M.ESTIMATOR_VELOCITY_HORIZ, "no horizontal velocity estimate"),
             (M.ESTIMATOR_POS_HORIZ_ABS, "no horizontal position (no GPS position fused recently)"),
             (M.ESTIMATOR_POS_VERT_ABS, "no vertical position (no barometer height fused recently)"))


def sensor_health(est) -> int:
    """SYS_STATUS ``onboard_control_sensors_health`` bits of ``ESTIMATOR_SENSORS`` (module rules)."""
    flags, fail = est.flags, est.innovation_fail_flags
    healthy = 0
    if flags & M.ESTIMATOR_POS_HORIZ_ABS and not fail & REJECT_GPS:
        healthy |= M.MAV_SYS_STATUS_SENSOR_GPS
    if not fail & (REJECT_MAG | REJECT_YAW):
        healthy |= M.MAV_SYS_STATUS_SENSOR_3D_MAG
    if flags & M.ESTIMATOR_POS_VERT_ABS and not fail & REJECT_VER_POS:
        healthy |= M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    if flags & M.ESTIMATOR_ATTITUDE:
        healthy |= M.MAV_SYS_STATUS_AHRS
    return healthy


def arming_problem(est, eph_limit_m: float) -> NotReady | None:
    """Why the estimate ``est`` (EstimatorStatus) does not let the vehicle arm, or None (module
    rules); ``eph_limit_m``: COM_POS_FS_EPH [m]."""
    for bit, what in _REQUIRED:
        if not est.flags & bit:
            return NotReady(f"estimator not ready: {what}")
    if not est.pos_horiz_accuracy_m <= eph_limit_m:
        return NotReady(f"estimator not ready: horizontal accuracy {est.pos_horiz_accuracy_m:.2f} m "
                        f"(COM_POS_FS_EPH {eph_limit_m:g} m)")
    return None


def gps_raw_fields(fix) -> tuple:
    """GPS_RAW_INT's constructor arguments from a HIL_GPS fix (contracts GpsFix): stamped with its
    delivery time; position, eph/epv [cm], fix type and satellites as received; vel its ground
    speed and cog the course of its velocity (UINT16_MAX below 1 cm/s, HIL_GPS's rule); h_acc /
    v_acc = eph / epv in mm (the receiver's 1-sigma accuracies); vel_acc = eph per second in mm/s
    (HIL_GPS carries no speed accuracy; the estimator assumes this one); alt_ellipsoid = alt."""
    vn, ve, _ = fix.vel_ned_cmps
    gs = min(65534, fix.ground_speed_cmps)
    cog = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100)) % 36000 if math.hypot(vn, ve) >= 1.0 else 65535
    return (fix.time_us, fix.fix_type, fix.lat_e7, fix.lon_e7, fix.alt_mm, fix.eph_cm, fix.epv_cm, gs, cog,
            fix.satellites, fix.alt_mm, 10 * fix.eph_cm, 10 * fix.epv_cm, 10 * fix.eph_cm, 0, 0)


def estimator_status_fields(time_us: int, est) -> tuple:
    """ESTIMATOR_STATUS's constructor arguments: the navigator's flags, test ratios and 1-sigma
    accuracies; hagl_ratio and tas_ratio 0 (no range finder, no airspeed sensor)."""
    return (time_us, est.flags & 0xFFFF, est.vel_ratio, est.pos_horiz_ratio, est.pos_vert_ratio, est.mag_ratio, 0.0,
            0.0, est.pos_horiz_accuracy_m, est.pos_vert_accuracy_m)
