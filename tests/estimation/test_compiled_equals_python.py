"""The compiled kernel and its uncompiled source give the same bits on a recorded input
sequence that goes through every branch: predictions at the horizon and in the output
predictor, GPS / baro / magnetometer fusion and their rejection, a position reset after a
persistent GPS jump, a yaw reset after a persistent magnetometer rejection, the replay."""
from __future__ import annotations

import numpy as np

from autopilot.estimation import ekf_kernel as K
from autopilot.estimation.error_state_ekf import ErrorStateEkf
from autopilot.estimation.estimator_params import EstimatorParams
from synthetic_flight import Helix, fly

PARAMS = EstimatorParams(gps_reset_timeout_s=0.3, yaw_reset_timeout_s=0.3)


def _recorded_inputs() -> tuple[np.ndarray, object]:
    rng = np.random.default_rng(7)
    flight = fly(Helix(), 1.6, rng)
    inp = flight.inputs.copy()
    # from 0.7 s on every GPS position is 50 m off: rejected, then reset after 0.3 s
    late = flight.gps_rows[flight.t[flight.gps_rows + 1] > 0.7]
    inp[late, K.IN_GPS_POS] += 50.0
    return inp, flight


def _run(compiled: bool, inp: np.ndarray, flight) -> tuple[list, ErrorStateEkf]:
    ekf = ErrorStateEkf(PARAMS, compiled=compiled)
    q_true = flight.quat(0)
    # start 2 rad off in yaw with a tight yaw variance: the magnetometer is rejected, then resets the yaw
    c, s = np.cos(1.0), np.sin(1.0)
    q0 = np.array([c * q_true[0] - s * q_true[3], c * q_true[1] - s * q_true[2],
                   c * q_true[2] + s * q_true[1], c * q_true[3] + s * q_true[0]])
    var = PARAMS.init_variances()
    var[8] = 1e-4
    ekf.reset(0.0, flight.p[0], flight.v[0], q0, variances=var)
    trace = []
    for row in inp:
        ret = ekf.step_input(row)
        sf, si, P = ekf.arrays()[:3]
        trace.append((ret, sf.copy(), si.copy(), P.copy()))
    return trace, ekf


def test_compiled_equals_uncompiled_bit_for_bit():
    inp, flight = _recorded_inputs()
    compiled, ekf_c = _run(True, inp, flight)
    python, ekf_p = _run(False, inp, flight)
    c = ekf_c.counters
    # the sequence exercised what it is meant to
    assert c.pos_fused > 0 and c.pos_rejected > 0 and c.pos_resets == 1
    assert c.vel_fused > 0 and c.hgt_fused > 0 and c.mag_fused > 0 and c.mag_rejected > 0
    assert c.yaw_resets == 1 and c.output_replays > 0
    assert len(compiled) == len(python)
    for k, (a, b) in enumerate(zip(compiled, python)):
        assert a[0] == b[0], f"return value differs at exchange {k}"
        assert a[1].tobytes() == b[1].tobytes(), f"float state differs at exchange {k}"
        assert np.array_equal(a[2], b[2]), f"int state differs at exchange {k}"
        assert a[3].tobytes() == b[3].tobytes(), f"covariance differs at exchange {k}"
