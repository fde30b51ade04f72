"""Innovation gates, rejection counts, resets and the solution flags.

Test ratio = innovation^2 / (gate^2 * innovation variance), as PX4's ESTIMATOR_STATUS
reports it: above 1 the measurement is rejected. Each test corrupts the synthetic sensor
stream of a hover (tests/estimation/synthetic_flight.py) and compares the
estimate with the truth.
"""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.estimation import ekf_kernel as K
from autopilot.estimation.error_state_ekf import ErrorStateEkf
from autopilot.estimation.estimator_params import EstimatorParams
from synthetic_flight import Hover, attitude_error, fly

DT = 0.002


@pytest.fixture(scope="module")
def hover():
    return fly(Hover(), 22.0, np.random.default_rng(42))


def _start(flight, params=EstimatorParams()) -> ErrorStateEkf:
    ekf = ErrorStateEkf(params)
    ekf.reset(0.0, flight.p[0], flight.v[0], flight.quat(0))
    return ekf


def _gps_row_after(flight, t_s: float) -> int:
    return int(flight.gps_rows[np.searchsorted(flight.t[flight.gps_rows + 1], t_s)])


def test_single_gps_outlier_is_rejected_and_the_estimate_stays(hover):
    inp = hover.inputs.copy()
    row = _gps_row_after(hover, 10.0)
    inp[row, K.IN_GPS_POS] += 50.0            # one fix 50 m north
    ekf = _start(hover)
    worst = 0.0
    seen_ratio, seen_glitch = 0.0, False
    for k in range(len(inp)):
        before = ekf.counters.pos_rejected
        ekf.step_input(inp[k])
        if ekf.counters.pos_rejected > before:
            seen_ratio = ekf.test_ratios.pos_horiz
            seen_glitch = bool(ekf.solution_flags & K.EST_GPS_GLITCH)
            assert ekf.innovation_fail_flags & K.REJECT_HOR_POS
        if row <= k < row + int(3.0 / DT):
            worst = max(worst, float(np.abs(ekf.position_ned_m - hover.p[k + 1]).max()))
    c = ekf.counters
    assert c.pos_rejected == 1 and c.pos_resets == 0
    # a 50 m innovation against sqrt(0.5^2 + P) ~ 0.55 m at a 5 sigma gate: ratio ~ 330
    assert seen_ratio > 100.0 and seen_glitch
    assert worst < 0.8                         # the estimate stays at the truth, not 50 m off
    assert not ekf.solution_flags & K.EST_GPS_GLITCH   # cleared by the next good fix


def test_persistent_gps_jump_resets_position_after_the_timeout(hover):
    inp = hover.inputs.copy()
    jump_at = 8.0
    late = hover.gps_rows[hover.t[hover.gps_rows + 1] >= jump_at]
    inp[late, K.IN_GPS_POS] += 50.0            # from 8 s on the receiver reports 50 m north
    ekf = _start(hover)
    reset_at = None
    for k in range(len(inp)):
        ekf.step_input(inp[k])
        if reset_at is None and ekf.counters.pos_resets:
            reset_at = hover.t[k + 1]
    c = ekf.counters
    assert c.pos_resets == 1 and c.pos_rejected > 0
    # rejected for EKF2-style 7 s (gps_reset_timeout_s) of horizon time; the horizon is 0.12 s late
    assert jump_at + 7.0 < reset_at < jump_at + 7.0 + 0.12 + 0.25
    # after the reset the filter follows the (shifted) GPS
    err = ekf.position_ned_m - (hover.p[-1] + np.array([50.0, 0.0, 0.0]))
    assert np.abs(err[:2]).max() < 1.0


def test_baro_outlier_is_rejected(hover):
    inp = hover.inputs.copy()
    k0 = int(10.0 / DT)
    inp[k0:k0 + 10, K.IN_BARO_HGT] += 20.0     # one 20 ms average 20 m high
    ekf = _start(hover)
    worst = 0.0
    for k in range(len(inp)):
        ekf.step_input(inp[k])
        if k >= k0:
            worst = max(worst, abs(ekf.position_ned_m[2] - hover.p[k + 1, 2]))
    assert ekf.counters.hgt_rejected >= 1
    assert worst < 0.1


def test_magnetic_disturbance_is_rejected(hover):
    inp = hover.inputs.copy()
    k0 = int(10.0 / DT)
    inp[k0:k0 + 250, K.IN_MAG + 1] += 0.2      # 0.5 s of a 0.2 G disturbance on body y
    ekf = _start(hover)
    worst = 0.0
    for k in range(len(inp)):
        ekf.step_input(inp[k])
        if k >= k0:
            worst = max(worst, float(np.abs(attitude_error(ekf.quat_frd_to_ned, hover.rot[k + 1])).max()))
    assert ekf.counters.mag_rejected >= 25    # every average of the 0.5 s
    assert ekf.counters.yaw_resets == 0
    assert worst < 0.03


def test_yaw_reset_after_persistent_magnetometer_rejection(hover):
    """A filter sure of a heading 2 rad wrong (yaw sigma 0.01 rad) rejects the magnetometer for
    yaw_reset_timeout_s, then resets its yaw to the magnetometer's heading. In hover, so that
    GPS velocity fused with the wrong heading does not also corrupt the tilt (with horizontal
    acceleration it does, and the remaining error lies along the field direction, which the
    magnetometer cannot see: it is then the GPS that removes it, over seconds)."""
    q = hover.quat(0)
    c, s = np.cos(1.0), np.sin(1.0)          # rotate 2 rad about NED down
    q0 = np.array([c * q[0] - s * q[3], c * q[1] - s * q[2], c * q[2] + s * q[1], c * q[3] + s * q[0]])
    params = EstimatorParams()
    var = params.init_variances()
    var[8] = 0.01 ** 2
    ekf = ErrorStateEkf(params)
    ekf.reset(0.0, hover.p[0], hover.v[0], q0, variances=var)
    reset_at, after_reset = None, None
    for k in range(len(hover.inputs)):
        ekf.step_input(hover.inputs[k])
        if reset_at is None and ekf.counters.yaw_resets:
            reset_at = hover.t[k + 1]
        if after_reset is None and reset_at is not None and hover.t[k + 1] >= reset_at + 0.1:
            after_reset = attitude_error(ekf.quat_frd_to_ned, hover.rot[k + 1])
    assert ekf.counters.yaw_resets == 1 and ekf.counters.mag_rejected > 0
    # the horizon is 0.12 s behind the output, the averages 20 ms long
    assert params.yaw_reset_timeout_s < reset_at < params.yaw_reset_timeout_s + 0.12 + 0.05
    # 2 rad gone at once; what remains is the hover's tilt / accelerometer-bias ambiguity seen
    # through the field direction, which the filter then carries as it does from a true start
    assert np.abs(after_reset).max() < 0.05
    end = attitude_error(ekf.quat_frd_to_ned, hover.rot[-1])
    assert np.all(np.abs(end) < 3.0 * np.sqrt(ekf.variances[6:9])) and np.abs(end).max() < 0.05


def test_position_flags_clear_without_gps(hover):
    inp = hover.inputs.copy()
    k0 = int(10.0 / DT)
    inp[k0:, K.IN_GPS_NEW] = 0.0               # GPS lost at 10 s
    ekf = _start(hover)
    for k in range(k0):
        ekf.step_input(inp[k])
    assert ekf.solution_flags & K.EST_POS_HORIZ_ABS and ekf.solution_flags & K.EST_VELOCITY_HORIZ
    for k in range(k0, k0 + int(2.0 / DT)):
        ekf.step_input(inp[k])
    f = ekf.solution_flags
    assert not f & K.EST_POS_HORIZ_ABS and not f & K.EST_POS_HORIZ_REL and not f & K.EST_VELOCITY_HORIZ
    assert f & K.EST_POS_VERT_ABS and f & K.EST_VELOCITY_VERT and f & K.EST_ATTITUDE   # baro still aiding


def test_measurements_valid_before_the_reset_are_dropped(hover):
    """A GPS sample arriving 50 ms after the reset was valid 70 ms before it: dropped, counted."""
    inp = hover.inputs.copy()
    k = int(round(0.05 / DT)) - 1
    assert inp[k, K.IN_GPS_NEW] == 0.0
    inp[k, K.IN_GPS_NEW] = 1.0
    inp[k, K.IN_GPS_POS:K.IN_GPS_POS + 3] = hover.p[0] + 30.0
    inp[k, K.IN_GPS_VEL:K.IN_GPS_VEL + 3] = 0.0
    inp[k, K.IN_GPS_EPH] = 0.5
    inp[k, K.IN_GPS_SACC] = 0.3
    ekf = _start(hover)
    for row in inp[:int(2.0 / DT)]:
        ekf.step_input(row)
    c = ekf.counters
    assert c.stale_measurements == 1 and c.pos_rejected == 0
    regular_arrivals_s = np.arange(0.05 + 0.12, 2.0, 0.2)      # the generator's GPS schedule
    assert c.pos_fused == len(regular_arrivals_s)                # every regular fix fused
