"""Available control authority index and static hover (autopilot/control/control_authority.py)
against sets whose distances are known by hand, an LP membership test, and the symmetries and
hover allocations a hexa's geometry gives."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from autopilot.control.control_authority import (available_control_authority, hover_yaw_torque_range,
                                                 min_max_hover, rotor_limits_with_failures)
from contracts.airframe import load_airframe, with_spin_layout


def test_box_distance_is_the_nearest_face():
    b = np.eye(4)
    lo, hi = np.zeros(4), np.ones(4)
    assert available_control_authority(b, lo, hi, [0.5, 0.5, 0.5, 0.3]) == pytest.approx(0.3, abs=1e-12)
    assert available_control_authority(b, lo, hi, [0.5, 0.5, 0.5, 1.2]) == pytest.approx(-0.2, abs=1e-12)


def test_diamond_in_two_dimensions():
    b = np.array([[1.0, 1.0], [1.0, -1.0]])      # the square [0,1]² turned 45° and stretched by √2
    lo, hi = np.zeros(2), np.ones(2)
    assert available_control_authority(b, lo, hi, [1.0, 0.0]) == pytest.approx(1 / math.sqrt(2), abs=1e-12)
    assert available_control_authority(b, lo, hi, [0.5, 0.0]) == pytest.approx(0.5 / math.sqrt(2), abs=1e-12)


def test_flat_set_has_no_authority():
    b = np.eye(4)
    assert available_control_authority(b, np.zeros(4), np.array([1.0, 1.0, 1.0, 0.0]), [0.5] * 4) == 0.0


def _hexa(layout="PNPNPN"):
    af = with_spin_layout(load_airframe("hexa_2kg"), layout)
    b = af.mixing_matrix()
    w_max = np.full(6, af.rotor_speed_max_radps ** 2)
    return af, b, w_max, np.array([af.weight_n(), 0.0, 0.0, 0.0])


def _attainable(b, lo, hi, u) -> bool:
    scale = 1.0 / np.abs(b).max(axis=1)
    res = linprog(np.zeros(b.shape[1]), A_eq=b * scale[:, None], b_eq=u * scale,
                  bounds=list(zip(lo, hi)), method="highs")
    return res.status == 0


def test_healthy_hexa_holds_a_ball_of_the_index_radius():
    af, b, w_max, g = _hexa()
    lo = np.zeros(6)
    rho = available_control_authority(b, lo, w_max, g)
    assert rho > 0.0
    rng = np.random.default_rng(5)
    for _ in range(40):
        u = rng.normal(size=4)
        assert _attainable(b, lo, w_max, g + 0.99 * rho * u / np.linalg.norm(u))
    # yaw is the weakest axis: hexa_2kg hovers at w_max / 2, so the most yaw torque at U1 = m g
    # puts the three clockwise rotors at w_max and the others at 0, 3 υ w_max; the ball fits inside
    yaw_reach = 3 * af.drag_torque_constant_nm_per_radps2 * w_max[0]
    assert rho <= yaw_reach
    assert _attainable(b, lo, w_max, g + np.array([0, 0, 0, 0.999 * yaw_reach]))
    assert not _attainable(b, lo, w_max, g + np.array([0, 0, 0, 1.001 * yaw_reach]))


@pytest.mark.parametrize("failed", range(6))
def test_alternating_hexa_loses_full_control_with_any_rotor(failed):
    """Du et al.: a PNPNPN hexa with one rotor stopped and thrusts ≥ 0 sits on the boundary of
    its attainable set at hover (index 0); the only zero-torque hover stops the opposite rotor
    too and shares the weight over the other four."""
    af, b, w_max, g = _hexa()
    healthy = np.ones(6, bool)
    healthy[failed] = False
    lo, hi = rotor_limits_with_failures(np.zeros(6), w_max, healthy)
    assert abs(available_control_authority(b, lo, hi, g)) < 1e-9
    assert available_control_authority(b[:3], lo, hi, g[:3]) > 0.5      # roll, pitch, thrust kept
    w = min_max_hover(b, lo, hi, g)
    opposite = (failed + 3) % 6
    assert w[failed] == 0.0 and w[opposite] == pytest.approx(0.0, abs=1.0)
    others = [r for r in range(6) if r not in (failed, opposite)]
    np.testing.assert_allclose(w[others], af.weight_n() / (4 * af.lift_constant_n_per_radps2), rtol=1e-9)
    yaw_lo, yaw_hi = hover_yaw_torque_range(b, lo, hi, g)
    assert min(abs(yaw_lo), abs(yaw_hi)) < 1e-12 and yaw_hi - yaw_lo > 0.1   # 0 only at one end


def _mirror_partner(af) -> list[int]:
    """The rotor each rotor maps to under the reflection about the arm bisector at −60°
    (azimuth a -> −120° − a), found from the geometry."""
    az = [r.azimuth_deg for r in af.rotors]
    out = []
    for a in az:
        m = (-120.0 - a + 180.0) % 360.0 - 180.0
        out.append(min(range(6), key=lambda k: abs(((az[k] - m + 180.0) % 360.0) - 180.0)))
    return out


def test_mirror_symmetric_failures_of_ppnnpn_give_equal_results():
    af, b, w_max, g = _hexa("PPNNPN")
    partner = _mirror_partner(af)
    assert sorted(partner) == list(range(6))
    # a mirror reverses the sense of rotation: the layout is symmetric iff partners spin opposite
    assert all(af.rotors[r].spin == -af.rotors[partner[r]].spin for r in range(6))
    rho = []
    for f in range(6):
        healthy = np.ones(6, bool)
        healthy[f] = False
        rho.append(available_control_authority(b, *rotor_limits_with_failures(np.zeros(6), w_max, healthy), g))
    for r in range(6):
        assert rho[r] == pytest.approx(rho[partner[r]], rel=1e-9, abs=1e-12)
    assert sum(x > 1e-6 for x in rho) == 4          # full control kept for four of the six failures
