"""The output state (what the attitude loop flies on) is the fusion-horizon state brought
forward through the IMU samples the horizon has not consumed yet: checked against an
independent strapdown integration (scipy's Rotation, the exact mid-interval attitude) of the
buffered samples from the horizon state, at exchanges right after a GPS fusion and between
fusions, and the horizon is the configured delay behind the newest sample."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from autopilot.estimation import ekf_kernel as K
from autopilot.estimation.error_state_ekf import ErrorStateEkf
from autopilot.estimation.estimator_params import EstimatorParams
from synthetic_flight import G, Helix, fly


def _strapdown(x: np.ndarray, samples: np.ndarray) -> np.ndarray:
    p, v = x[0:3].copy(), x[3:6].copy()
    rot = Rotation.from_quat([x[7], x[8], x[9], x[6]])
    bg, ba = x[10:13], x[13:16]
    for s in samples:
        dt, w, f = s[1], s[2:5] - bg, s[5:8] - ba
        a = (rot * Rotation.from_rotvec(0.5 * w * dt)).apply(f) + np.array([0.0, 0.0, G])
        p += v * dt + 0.5 * a * dt * dt
        v += a * dt
        rot = rot * Rotation.from_rotvec(w * dt)
    x_, y_, z_, w_ = rot.as_quat()
    return np.concatenate([p, v, np.sign(w_) * np.array([w_, x_, y_, z_])])


def test_output_is_the_horizon_state_predicted_through_the_buffer():
    params = EstimatorParams()
    flight = fly(Helix(), 4.0, np.random.default_rng(11))
    ekf = ErrorStateEkf(params)
    ekf.reset(0.0, flight.p[0], flight.v[0], flight.quat(0))
    sf, si, _, _, imu = ekf.arrays()[:5]
    checked_after_fusion = checked_between = 0
    for k, row in enumerate(flight.inputs):
        ret = ekf.step_input(row)
        if k < 200 or k % 37 and not ret & K.RET_CORRECTED:
            continue
        n, head = int(si[K.I_IMU_COUNT]), int(si[K.I_IMU_HEAD])
        assert n == round(params.horizon_delay_s / 0.002)   # 60 samples between horizon and output
        assert abs((ekf.time_s - ekf.horizon_time_s) - params.horizon_delay_s) < 1e-9
        samples = imu[[(head + j) % K.IMU_CAP for j in range(n)]]
        want = _strapdown(sf[K.S_H:K.S_H + K.X_SIZE], samples)
        got = sf[K.S_O:K.S_O + 10]
        assert np.abs(got[0:3] - want[0:3]).max() < 1e-6
        assert np.abs(got[3:6] - want[3:6]).max() < 1e-5
        assert np.abs(got[6:10] - want[6:10]).max() < 1e-9
        if ret & K.RET_CORRECTED:
            checked_after_fusion += 1
        else:
            checked_between += 1
    assert checked_after_fusion > 100 and checked_between > 30
