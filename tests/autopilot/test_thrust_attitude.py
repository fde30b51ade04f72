"""Eq. (25) against eq. (24)'s definitions of u1..u3, hand values, and the optional limits."""
import math

import numpy as np
import pytest

from autopilot.control.thrust_attitude import ThrustAttitudeLimits, thrust_attitude

M, G = 2.0, 9.81
MG = M * G


def forces_of(thrust, roll, pitch, yaw):
    """u1..u3 of eq. (24), written out independently (u3 excludes gravity)."""
    cf, sf, ct, st, cp, sp = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return ((cp * st * cf + sp * sf) * thrust, (sp * st * cf - cp * sf) * thrust, ct * cf * thrust - MG)


def test_eq25_inverts_eq24_over_random_inputs():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        u1, u2 = rng.uniform(-30.0, 30.0, 2)
        u3 = rng.uniform(-0.95 * MG, 30.0)  # u3 + mg > 0: the arctan branch of (25) is exact
        yaw = rng.uniform(-math.pi, math.pi)
        out = thrust_attitude(u1, u2, u3, yaw, M, G)
        assert not out.limited
        r1, r2, r3 = forces_of(out.thrust_n, out.roll_d_rad, out.pitch_d_rad, yaw)
        assert abs(r1 - u1) < 1e-12 and abs(r2 - u2) < 1e-12 and abs(r3 - u3) < 1e-12


def test_hand_values():
    out = thrust_attitude(0.0, 0.0, 0.0, 0.3, M, G)
    assert out == (MG, 0.0, 0.0, False)
    # forward force equal to weight, yaw 0: 45 deg pitch, thrust sqrt(2) mg
    out = thrust_attitude(MG, 0.0, 0.0, 0.0, M, G)
    assert out.thrust_n == pytest.approx(math.sqrt(2) * MG, abs=1e-12)
    assert out.pitch_d_rad == pytest.approx(math.pi / 4, abs=1e-12)
    assert out.roll_d_rad == pytest.approx(0.0, abs=1e-12)
    # force along -y (right) with yaw 0 needs positive roll (R e3 has y-component -sin(roll))
    out = thrust_attitude(0.0, -MG, 0.0, 0.0, M, G)
    assert out.roll_d_rad == pytest.approx(math.pi / 4, abs=1e-12)
    assert out.pitch_d_rad == pytest.approx(0.0, abs=1e-12)
    # yaw 90 deg: a +y force is "forward", so it is pitch
    out = thrust_attitude(0.0, MG, 0.0, math.pi / 2, M, G)
    assert out.pitch_d_rad == pytest.approx(math.pi / 4, abs=1e-12)
    assert out.roll_d_rad == pytest.approx(0.0, abs=1e-12)


def test_paper_literal_arctan_flip_and_singularity_without_nan():
    # u3 + mg = -1 < 0: the printed arctan gives -pi/4 for a forward demand (the flip of docs/controller.md §9)
    out = thrust_attitude(1.0, 0.0, -MG - 1.0, 0.0, M, G)
    assert out.pitch_d_rad == pytest.approx(-math.pi / 4, abs=1e-12)
    # u3 + mg = 0: arctan's limit +-pi/2; everything zero: level, zero thrust
    assert thrust_attitude(1.0, 0.0, -MG, 0.0, M, G).pitch_d_rad == pytest.approx(math.pi / 2)
    assert thrust_attitude(-1.0, 0.0, -MG, 0.0, M, G).pitch_d_rad == pytest.approx(-math.pi / 2)
    assert thrust_attitude(0.0, 0.0, -MG, 0.0, M, G) == (0.0, 0.0, 0.0, False)


@pytest.mark.parametrize("limits", [ThrustAttitudeLimits(),
                                    ThrustAttitudeLimits(floor_frac=0.2, tilt_max_rad=0.5, tilt_mode="box"),
                                    ThrustAttitudeLimits(tilt_max_rad=0.5, tilt_mode="cone",
                                                         thrust_min_n=1.0, thrust_max_n=40.0)])
def test_never_nan(limits):
    vals = (0.0, 1e-300, -1e-300, 1.0, -1.0, MG, -MG, 1e6, -1e6)
    for u1 in vals:
        for u2 in vals:
            for u3 in vals + (-MG - 1e-12, -MG + 1e-12):
                out = thrust_attitude(u1, u2, u3, 0.7, M, G, limits)
                assert all(math.isfinite(v) for v in out[:3]), (u1, u2, u3, out)


def test_vertical_floor():
    out = thrust_attitude(0.0, 0.0, -30.0, 0.0, M, G, ThrustAttitudeLimits(floor_frac=0.2))
    assert out.limited and out.thrust_n == pytest.approx(0.2 * MG, abs=1e-12)
    # with the floor the pitch stays on the upward branch
    out = thrust_attitude(3.0, 0.0, -30.0, 0.0, M, G, ThrustAttitudeLimits(floor_frac=0.2))
    assert out.pitch_d_rad == pytest.approx(math.atan(3.0 / (0.2 * MG)), abs=1e-12)


def test_cone_limit_keeps_vertical_force_and_horizontal_direction():
    lim = ThrustAttitudeLimits(tilt_max_rad=0.4, tilt_mode="cone")
    rng = np.random.default_rng(1)
    for _ in range(300):
        u1, u2 = rng.uniform(-60.0, 60.0, 2)
        u3 = rng.uniform(-0.5 * MG, 10.0)
        yaw = rng.uniform(-math.pi, math.pi)
        out = thrust_attitude(u1, u2, u3, yaw, M, G, lim)
        r1, r2, r3 = forces_of(out.thrust_n, out.roll_d_rad, out.pitch_d_rad, yaw)
        tilt = math.atan2(math.hypot(r1, r2), r3 + MG)
        assert tilt <= 0.4 + 1e-12
        assert r3 == pytest.approx(u3, abs=1e-9)
        assert r1 * u2 - r2 * u1 == pytest.approx(0.0, abs=1e-9)  # parallel horizontal force
        assert r1 * u1 + r2 * u2 >= 0.0
        assert out.limited == (math.atan2(math.hypot(u1, u2), u3 + MG) > 0.4)


def test_box_limit_clips_angles_and_keeps_vertical_force():
    lim = ThrustAttitudeLimits(tilt_max_rad=0.3, tilt_mode="box")
    out = thrust_attitude(MG, -MG, 0.0, 0.0, M, G, lim)
    assert out.roll_d_rad == pytest.approx(0.3) and out.pitch_d_rad == pytest.approx(0.3)
    assert out.thrust_n * math.cos(0.3) ** 2 == pytest.approx(MG, abs=1e-12)
    # a downward demand under a tilt limit is zero thrust, not an inverted vehicle
    out = thrust_attitude(1.0, 0.0, -2 * MG, 0.0, M, G, lim)
    assert out.thrust_n == pytest.approx(0.0, abs=1e-12) and abs(out.pitch_d_rad) <= 0.3


def test_thrust_limits_keep_direction():
    lim = ThrustAttitudeLimits(thrust_min_n=5.0, thrust_max_n=25.0)
    out = thrust_attitude(MG, 0.0, 0.0, 0.0, M, G, lim)
    assert out.thrust_n == 25.0 and out.pitch_d_rad == pytest.approx(math.pi / 4) and out.limited
    out = thrust_attitude(0.0, 0.0, -MG + 1.0, 0.0, M, G, lim)
    assert out.thrust_n == 5.0 and out.limited
