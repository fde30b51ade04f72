"""contracts/mission.py: the derivatives the controllers are given are the derivatives of the
reference and the bounds they come with (central differences of the positions and values,
independent of the closed forms), and the kept sample is the one a fresh mission computes."""
from __future__ import annotations

import math

import numpy as np
import pytest

from contracts.mission import AxisEnvelope, Bound, Helix, Mission, SineTerm, mission_time_s

H = 1e-5
HELIX = Helix(centre_m=(1.0, -2.0, 0.5), radius_m=0.7, angular_rate_rps=1.3, phase_rad=0.4, climb_rate_mps=0.25,
              yaw_amplitude_rad=0.8, yaw_angular_rate_rps=0.6, duration_s=20.0)
ENV = (AxisEnvelope(Bound(-0.5, 0.0, (SineTerm(0.4, 1.0),)), Bound(0.6, 0.0, (SineTerm(0.1, 1.0, math.pi / 2),))),
       AxisEnvelope(Bound(-0.5, 0.1, (SineTerm(0.4, 1.0, math.pi / 2), SineTerm(0.05, 3.0, 0.2))),
                    Bound(0.6, 0.0, (SineTerm(0.1, 1.0),))),
       AxisEnvelope(Bound(-0.8, 0.5), Bound(0.8, 0.5)))
TIMES = np.linspace(-2.0, 25.0, 37)


def _d(f, t):
    return (np.asarray(f(t + H)) - np.asarray(f(t - H))) / (2 * H)


def test_helix_derivatives_are_the_derivatives_of_its_position_and_yaw():
    for t in TIMES:
        assert HELIX.velocity(t) == pytest.approx(_d(HELIX.position, t), abs=1e-8)
        assert HELIX.acceleration(t) == pytest.approx(_d(HELIX.velocity, t), abs=1e-8)
        assert HELIX.yaw_rate(t) == pytest.approx(_d(HELIX.yaw, t), abs=1e-8)


def test_the_helix_is_a_circle_of_its_radius_about_its_centre_climbing_at_its_rate():
    for t in TIMES:
        x, y, z = HELIX.position(t)
        assert math.hypot(x - 1.0, y + 2.0) == pytest.approx(0.7, abs=1e-12)
        assert z == pytest.approx(0.5 + 0.25 * t, abs=1e-12)
        assert math.hypot(*HELIX.velocity(t)[:2]) == pytest.approx(0.7 * 1.3, abs=1e-12)   # |v| = r w
        assert math.hypot(*HELIX.acceleration(t)[:2]) == pytest.approx(0.7 * 1.3 ** 2, abs=1e-12)   # r w^2


def test_bound_rates_are_the_derivatives_of_the_bounds():
    for env in ENV:
        for b in (env.lower, env.upper):
            for t in TIMES:
                assert b.rate(t) == pytest.approx(float(_d(b.value, t)), abs=1e-8)


def test_a_sample_is_reference_and_margins_and_the_kept_one_is_a_fresh_ones():
    m = Mission(HELIX, ENV, ((0.0, 0.0, 0.0), (5.0, 5.0, 1.0)))
    for t in TIMES:
        s = m.sample(t)
        again = m.sample(t)
        fresh = Mission(HELIX, ENV).sample(t)
        assert again is s and s == fresh
        assert s.pos_m == HELIX.position(t) and s.vel_mps == HELIX.velocity(t) and s.yaw_rad == HELIX.yaw(t)
        for n in range(3):
            ka, kb, dka, dkb = s.margins[n]
            assert ka == pytest.approx(s.pos_m[n] - ENV[n].lower.value(t), abs=1e-12)
            assert kb == pytest.approx(ENV[n].upper.value(t) - s.pos_m[n], abs=1e-12)
            assert (dka, dkb) == pytest.approx((float(_d(lambda u: m.margins(n, u)[0], t)),
                                                float(_d(lambda u: m.margins(n, u)[1], t))), abs=1e-7)
    assert m.offset(1) == (5.0, 5.0, 1.0) and Mission(HELIX, ENV).offset(3) == (0.0, 0.0, 0.0)


def test_mission_time_is_seconds_since_the_start():
    assert mission_time_s(3_500_000, 1_000_000) == 2.5 and mission_time_s(250) == 0.00025
    assert mission_time_s(0, 2_000_000) == -2.0
