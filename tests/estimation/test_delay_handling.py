"""The delayed fusion horizon measurably beats the same filter fusing the delayed GPS as if
it were current.

Both filters get the same sensor stream (GPS at 5 Hz, its samples 120 ms old on arrival) over
the 30 s helix (speed ~2.1 m/s: a 120 ms lag is ~0.25 m along track, and ~0.26 m/s of
centripetal velocity change). One runs its horizon 120 ms behind the newest IMU sample
(gps_delay_s = 0.12) and predicts its output forward; the other has gps_delay_s = 0: the
horizon is the newest sample and each GPS sample is fused as if it were taken now.
"""
from __future__ import annotations

import numpy as np

from autopilot.estimation.error_state_ekf import ErrorStateEkf
from autopilot.estimation.estimator_params import EstimatorParams
from filter_replay import replay
from synthetic_flight import Helix, fly


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(a * a, axis=1))))


def test_horizon_beats_fusing_delayed_gps_as_current():
    ratios_pos, ratios_vel = [], []
    for seed in range(3):
        flight = fly(Helix(), 30.0, np.random.default_rng(300 + seed))
        rms = {}
        for name, params in (("horizon", EstimatorParams()), ("as_current", EstimatorParams(gps_delay_s=0.0))):
            ekf = ErrorStateEkf(params)
            ekf.reset(0.0, flight.p[0], flight.v[0], flight.quat(0))
            rec = replay(ekf, flight, every=10)
            late = rec.t_out >= 5.0
            rms[name] = (_rms(rec.pos_err_out[late]), _rms(rec.vel_err_out[late]))
        ratios_pos.append(rms["horizon"][0] / rms["as_current"][0])
        ratios_vel.append(rms["horizon"][1] / rms["as_current"][1])
        print(f"seed {seed}: position RMS {rms['horizon'][0]:.3f} vs {rms['as_current'][0]:.3f} m, "
              f"velocity RMS {rms['horizon'][1]:.3f} vs {rms['as_current'][1]:.3f} m/s")
    # measured: position ratio 0.61 on average (0.44-0.85), velocity 0.58 (0.49-0.76); asserted
    # with a margin on the average, and every seed better
    assert np.mean(ratios_pos) < 0.8 and max(ratios_pos) < 0.95
    assert np.mean(ratios_vel) < 0.75 and max(ratios_vel) < 0.95
