"""Output errors against the truth on the helix and in hover, default parameters.

The filter starts at the true pose with the default initial covariance and zero biases, while
the simulated IMU has turn-on biases (0.0087 rad/s, 0.196 m/s^2 standard deviation); errors
are taken on the output (the newest IMU sample, what the attitude loop flies on) from 10 s on.
Bounds and why:
  * horizontal position: GPS 0.5 m per axis at 5 Hz; the filter's own horizontal sigma settles
    at ~0.22 m: RMS < 0.35 m, max < 0.9 m (~4 sigma);
  * vertical position: baro 0.083 m per 2 ms sample, averaged over 20 ms and fused at 50 Hz:
    max < 0.1 m;
  * velocity: GPS 0.3 m/s per axis at 5 Hz plus the accelerometer: RMS < 0.25 m/s, any axis
    < 0.5 m/s;
  * attitude: tilt is held by the GPS velocity against the accelerometer, yaw by the
    magnetometer (0.0028 G per averaged axis against a 0.21 G horizontal field): tilt < 0.03 rad,
    yaw < 0.06 rad, while the accelerometer bias is still converging.
"""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.estimation import ekf_kernel as K
from autopilot.estimation.error_state_ekf import ErrorStateEkf
from filter_replay import replay
from synthetic_flight import Helix, Hover, fly


@pytest.mark.parametrize("trajectory", [Helix(), Hover()], ids=["helix", "hover"])
@pytest.mark.parametrize("seed", [500, 501])
def test_output_errors_bounded(trajectory, seed):
    flight = fly(trajectory, 30.0, np.random.default_rng(seed))
    ekf = ErrorStateEkf()
    ekf.reset(0.0, flight.p[0], flight.v[0], flight.quat(0))
    rec = replay(ekf, flight, every=10)
    late = rec.t_out >= 10.0
    horiz = np.linalg.norm(rec.pos_err_out[late, :2], axis=1)
    vel = rec.vel_err_out[late]
    att = rec.att_err_out[late]
    print(f"horizontal RMS {np.sqrt(np.mean(horiz ** 2)):.3f} max {horiz.max():.3f} m, "
          f"vertical max {np.abs(rec.pos_err_out[late, 2]).max():.3f} m, "
          f"velocity RMS {np.sqrt(np.mean(np.sum(vel ** 2, axis=1))):.3f} m/s, "
          f"tilt max {np.abs(att[:, :2]).max():.4f}, yaw max {np.abs(att[:, 2]).max():.4f} rad")
    assert np.sqrt(np.mean(horiz ** 2)) < 0.35
    assert horiz.max() < 0.9
    assert np.abs(rec.pos_err_out[late, 2]).max() < 0.1
    assert np.sqrt(np.mean(np.sum(vel ** 2, axis=1))) < 0.25
    assert np.abs(vel).max() < 0.5
    assert np.abs(att[:, :2]).max() < 0.03
    assert np.abs(att[:, 2]).max() < 0.06
    # every source aiding: attitude, horizontal and vertical velocity, horizontal position
    # (relative and absolute), vertical position; no glitch
    want = (K.EST_ATTITUDE | K.EST_VELOCITY_HORIZ | K.EST_VELOCITY_VERT | K.EST_POS_HORIZ_REL
            | K.EST_POS_HORIZ_ABS | K.EST_POS_VERT_ABS | K.EST_PRED_POS_HORIZ_REL | K.EST_PRED_POS_HORIZ_ABS)
    assert ekf.solution_flags == want
    assert ekf.fault_flags == 0
    assert ekf.counters.dropped_samples == 0
