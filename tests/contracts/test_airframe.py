"""Airframe tables: mixer from the rotor table vs the matrix written out by hand, the
closed-form inverse of docs/controller.md §10.2, hover helpers, and loud validation errors."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from contracts.airframe import AIRFRAME_DIR, load_airframe
from contracts.config_error import ConfigError


def spec_mix(b: float, L: float, ups: float) -> np.ndarray:
    """docs/controller.md §10.1, written out by hand."""
    r3 = math.sqrt(3.0) / 2.0
    return np.array([
        [b, b, b, b, b, b],
        [b * L / 2, -b * L / 2, -b * L, -b * L / 2, b * L / 2, b * L],
        [-b * L * r3, -b * L * r3, 0.0, b * L * r3, b * L * r3, 0.0],
        [ups, -ups, ups, -ups, ups, -ups],
    ])


def spec_inverse(U: np.ndarray, b: float, L: float, ups: float) -> np.ndarray:
    """docs/controller.md §10.2 closed form: Ω_r² from (U1, U2, U3, U4)."""
    p = np.array([0.5, -0.5, -1.0, -0.5, 0.5, 1.0])
    q = np.array([-1.0, -1.0, 0.0, 1.0, 1.0, 0.0])
    s = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    return (U[0] / (6 * b) + p * U[1] / (3 * b * L) + q * U[2] / (2 * math.sqrt(3) * b * L)
            + s * U[3] / (6 * ups))


@pytest.mark.parametrize("name", ["paper", "hexa_2kg"])
def test_mixing_matrix_matches_spec(name):
    a = load_airframe(name)
    b, L, ups = a.lift_constant_n_per_radps2, a.rotors[0].arm_m, a.drag_torque_constant_nm_per_radps2
    np.testing.assert_allclose(a.mixing_matrix(), spec_mix(b, L, ups), rtol=0, atol=1e-15 * b)


@pytest.mark.parametrize("name", ["paper", "hexa_2kg"])
def test_closed_form_inverse_round_trips(name):
    a = load_airframe(name)
    b, L, ups = a.lift_constant_n_per_radps2, a.rotors[0].arm_m, a.drag_torque_constant_nm_per_radps2
    rng = np.random.default_rng(3)
    for _ in range(20):
        U = np.array([rng.uniform(5, 40), rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.1, 0.1)])
        w = spec_inverse(U, b, L, ups)
        np.testing.assert_allclose(a.mixing_matrix() @ w, U, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a.mixing_pinv() @ U, w, rtol=1e-9, atol=1e-9 * np.abs(w).max())


def test_paper_geometry_rotor_positions():
    a = load_airframe("paper")
    xy = a.rotor_positions_b_m()
    L = 0.3
    # rotor 1 at +30°, rotor 3 at −90° (right side), rotor 6 at +90° (left side)
    np.testing.assert_allclose(xy[0], [L * math.sqrt(3) / 2, L / 2], atol=1e-15)
    np.testing.assert_allclose(xy[2], [0.0, -L], atol=1e-15)
    np.testing.assert_allclose(xy[5], [0.0, L], atol=1e-15)
    assert [r.spin for r in a.rotors] == [1, -1, 1, -1, 1, -1]


def test_paper_values_of_spec():
    a = load_airframe("paper")
    assert a.mass_kg == 2.0 and a.inertia_kgm2 == (1.2416, 1.2416, 2.4832)
    assert a.drag_coeff_nspm == (0.01, 0.01, 0.01) and a.damping_torque_coeff_nmsprad == (0.1, 0.1, 0.1)
    assert a.rotor_inertia_kgm2 == 6e-5 and a.lift_constant_n_per_radps2 == 3e-5
    assert a.drag_torque_constant_nm_per_radps2 == 7.5e-7 and a.channel_input_limit_radps2 == 40.0
    assert a.motor_time_constant_s == 0.0
    assert a.hover_thrust_fraction() < 1.0


def test_hover_helpers_hexa_2kg():
    a = load_airframe("hexa_2kg")
    # hover at about half of max thrust
    assert abs(a.hover_thrust_fraction() - 0.5) < 0.05
    om = a.hover_rotor_speed_radps()
    assert abs(6 * a.lift_constant_n_per_radps2 * om ** 2 - 2.0 * 9.81) < 1e-9
    c = a.hover_command()
    assert abs(a.rotor_speed_min_radps + c * (a.rotor_speed_max_radps - a.rotor_speed_min_radps) - om) < 1e-9


def test_hexa_2kg_is_realistic():
    a = load_airframe("hexa_2kg")
    jx, jy, jz = a.inertia_kgm2
    assert 0.02 <= jx <= 0.03 and 0.02 <= jy <= 0.03 and 0.04 <= jz <= 0.05
    assert all(r.arm_m == 0.275 for r in a.rotors)
    assert 0.02 <= a.motor_time_constant_s <= 0.05
    assert all(0.1 <= k <= 0.3 for k in a.drag_coeff_nspm)
    assert all(d < 0 for d in a.damping_torque_coeff_nmsprad)   # real aerodynamic damping


def _write(tmp_path: Path, **changes) -> Path:
    data = yaml.safe_load((AIRFRAME_DIR / "hexa_2kg.yaml").read_text())
    for k, v in changes.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("changes, key", [
    ({"mass_kgs": 2.0}, "mass_kgs"),
    ({"mass_kg": -1.0}, "mass_kg"),
    ({"inertia_kgm2": [0.02, 0.0, 0.04]}, "inertia_kgm2"),
    ({"inertia_kgm2": [0.01, 0.01, 0.05]}, "inertia_kgm2"),          # violates Jz <= Jx + Jy
    ({"inertia_kgm2": [0.02, 0.02]}, "inertia_kgm2"),
    ({"rotor_speed_min_radps": 1000.0}, "rotor_speed_min_radps"),
    ({"lift_constant_n_per_radps2": "big"}, "lift_constant_n_per_radps2"),
    ({"motor_time_constant_s": -0.01}, "motor_time_constant_s"),
    ({"lift_constant_n_per_radps2": 1e-7}, "rotor_speed_max_radps"),  # cannot hover
    ({"channel_input_limit_radps2": None}, "channel_input_limit_radps2"),
    ({"rotors": [{"azimuth_deg": 0, "arm_m": 0.2, "spin": 2}] * 6}, "spin"),
    ({"rotors": [{"azimuth_deg": 0, "arm_m": 0.2, "spin": 1, "tilt": 0}] * 6}, "tilt"),
    ({"rotors": [{"azimuth_deg": 0, "arm_m": 0.2, "spin": 1}] * 6}, "rotors"),   # rank < 4
])
def test_bad_yaml_names_file_and_key(tmp_path, changes, key):
    p = _write(tmp_path, **changes)
    with pytest.raises(ConfigError) as err:
        load_airframe(p)
    msg = str(err.value)
    assert str(p) in msg and key in msg and "\n" not in msg


def test_unknown_builtin_name():
    with pytest.raises(ConfigError, match="no_such_frame"):
        load_airframe("no_such_frame")


def test_spin_layout_of_the_built_in_hexas_is_alternating():
    for name in ("paper", "hexa_2kg"):
        assert load_airframe(name).spin_layout() == "PNPNPN"


def test_with_spin_layout_changes_only_the_yaw_row():
    from contracts.airframe import with_spin_layout
    a = load_airframe("hexa_2kg")
    b = with_spin_layout(a, "ppnnpn")
    assert b.spin_layout() == "PPNNPN" and [r.spin for r in b.rotors] == [1, 1, -1, -1, 1, -1]
    ma, mb = a.mixing_matrix(), b.mixing_matrix()
    assert np.array_equal(ma[:3], mb[:3])
    ups = a.drag_torque_constant_nm_per_radps2
    assert np.array_equal(mb[3], ups * np.array([1.0, 1.0, -1.0, -1.0, 1.0, -1.0]))
    assert with_spin_layout(a, "PNPNPN") == a


@pytest.mark.parametrize("layout", ["PNPNP", "PNPNPX", 3])
def test_with_spin_layout_rejects_bad_layouts_in_one_line(layout):
    from contracts.airframe import with_spin_layout
    with pytest.raises(ConfigError) as err:
        with_spin_layout(load_airframe("hexa_2kg"), layout, where="--spin-layout")
    assert "--spin-layout" in str(err.value) and "\n" not in str(err.value)
