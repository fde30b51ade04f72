"""contracts/rotation.py against independent truths: rotations whose effect on a vector is known
by hand, SciPy's ``Rotation`` (an independent implementation of Z-Y-X Euler angles, matrices
and quaternions), and the kinematics R' = R [omega]x integrated numerically for the Euler-rate
matrix."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from contracts import rotation as rot

RNG = np.random.default_rng(7)
#: roll, yaw in (-pi, pi], pitch inside (-pi/2, pi/2): the ranges the module returns
EULERS = np.column_stack([RNG.uniform(-math.pi, math.pi, 200), RNG.uniform(-1.5, 1.5, 200),
                          RNG.uniform(-math.pi, math.pi, 200)])


def _scipy(euler: np.ndarray) -> Rotation:
    """Body -> world R = Rz(yaw) Ry(pitch) Rx(roll): intrinsic z-y'-x'' ("ZYX") in SciPy."""
    e = np.asarray(euler)
    return Rotation.from_euler("ZYX", np.stack([e[..., 2], e[..., 1], e[..., 0]], axis=-1))


def _wxyz(r: Rotation) -> np.ndarray:
    q = r.as_quat()                            # SciPy: scalar last
    q = np.concatenate([q[..., 3:], q[..., :3]], axis=-1)
    return np.where(q[..., :1] < 0, -q, q)


@pytest.mark.parametrize("euler, body, world", [
    ((0.0, 0.0, math.pi / 2), (1, 0, 0), (0, 1, 0)),     # yaw +90 deg: forward points along W's y
    ((0.0, math.pi / 2, 0.0), (1, 0, 0), (0, 0, -1)),    # pitch +90 deg about y: forward points down
    ((math.pi / 2, 0.0, 0.0), (0, 1, 0), (0, 0, 1)),     # roll +90 deg about x: left points up
    ((0.0, 0.0, math.pi), (1, 0, 0), (-1, 0, 0)),
])
def test_known_rotations_move_a_body_vector_where_expected(euler, body, world):
    r = rot.euler_to_rotmat(np.array(euler))
    assert r @ np.array(body, float) == pytest.approx(np.array(world, float), abs=1e-12)
    q = rot.euler_to_quat(np.array(euler))
    v = rot.quat_multiply(rot.quat_multiply(q, np.array([0.0, *body])), q * np.array([1, -1, -1, -1]))
    assert v[0] == pytest.approx(0.0, abs=1e-12) and v[1:] == pytest.approx(np.array(world, float), abs=1e-12)


def test_matrices_and_quaternions_are_scipys():
    ref = _scipy(EULERS)
    assert np.allclose(rot.euler_to_rotmat(EULERS), ref.as_matrix(), atol=1e-12)
    assert np.allclose(rot.euler_to_quat(EULERS), _wxyz(ref), atol=1e-12)
    assert np.all(rot.euler_to_quat(EULERS)[:, 0] >= 0.0)
    assert np.allclose(rot.quat_to_rotmat(_wxyz(ref)), ref.as_matrix(), atol=1e-12)


def test_euler_round_trips_through_matrix_and_quaternion():
    assert np.allclose(rot.rotmat_to_euler(rot.euler_to_rotmat(EULERS)), EULERS, atol=1e-10)
    assert np.allclose(rot.quat_to_euler(rot.euler_to_quat(EULERS)), EULERS, atol=1e-10)
    ypr = _scipy(EULERS).as_euler("ZYX")
    assert np.allclose(rot.rotmat_to_euler(_scipy(EULERS).as_matrix()), ypr[:, ::-1], atol=1e-10)


def test_matrix_to_quaternion_is_scipys_also_where_a_naive_extraction_divides_by_zero():
    hard = [Rotation.from_rotvec(math.pi * np.array(a, float) / np.linalg.norm(a))   # rotations by pi
            for a in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, -1, 1))]
    hard += [Rotation.from_euler("ZYX", (0.4, s * math.pi / 2, -0.7)) for s in (1, -1)]   # gimbal lock
    hard += [Rotation.identity(), Rotation.from_rotvec((0.0, 0.0, math.pi - 1e-9))]
    for r in hard + [_scipy(e) for e in EULERS[:50]]:
        q = rot.rotmat_to_quat(r.as_matrix())
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12) and q[0] >= 0.0
        # q and -q are the same attitude: compare the rotations, and the sign rule w >= 0
        assert np.allclose(rot.quat_to_rotmat(q), r.as_matrix(), atol=1e-9), r.as_rotvec()
        if abs(q[0]) > 1e-9:
            assert np.allclose(q, _wxyz(r), atol=1e-9)


def test_the_hamilton_product_composes_rotations_as_scipy_does():
    a, b = _scipy(EULERS[:100]), _scipy(EULERS[100:])
    got = rot.quat_multiply(_wxyz(a), _wxyz(b))
    assert np.allclose(rot.quat_to_rotmat(got), (a * b).as_matrix(), atol=1e-12)


def test_euler_rates_are_the_derivative_of_the_angles_of_the_rotating_body():
    """R' = R [omega]x (omega in B): angles of R exp([omega]x dt) differenced centrally."""
    dt = 1e-6
    for e in EULERS[:40]:
        e = np.array([e[0] * 0.45, e[1] * 0.9, e[2]])          # away from |roll| near pi (angle wrap)
        w = RNG.normal(0.0, 1.5, 3)
        r = rot.euler_to_rotmat(e)
        ahead = rot.rotmat_to_euler(r @ Rotation.from_rotvec(w * dt).as_matrix())
        behind = rot.rotmat_to_euler(r @ Rotation.from_rotvec(-w * dt).as_matrix())
        rate = np.array([math.remainder(d, 2 * math.pi) for d in ahead - behind]) / (2 * dt)
        assert rot.body_rates_to_euler_rates(e, w) == pytest.approx(rate, rel=1e-5, abs=1e-5)


def test_ned_frd_conversions_are_the_flip_about_x():
    """R_ned_frd = F R F with F = diag(1, -1, -1); every conversion is its own inverse."""
    f = np.diag([1.0, -1.0, -1.0])
    r = rot.euler_to_rotmat(EULERS)
    ned = f @ r @ f
    assert np.allclose(_scipy(rot.euler_w_to_ned(EULERS)).as_matrix(), ned, atol=1e-12)
    assert np.allclose(rot.quat_to_rotmat(rot.quat_w_to_ned(rot.euler_to_quat(EULERS))), ned, atol=1e-12)
    v = RNG.normal(size=(10, 3))
    assert np.array_equal(rot.vec_w_to_ned(v), v @ f) and np.array_equal(rot.vec_flu_to_frd(v), v @ f)
    for conv, x in ((rot.vec_w_to_ned, v), (rot.euler_w_to_ned, EULERS), (rot.quat_w_to_ned, rot.euler_to_quat(EULERS))):
        assert np.array_equal(conv(conv(x)), x)
    # W's x is north, y west, z up: a point 2 m north, 3 m west, 1 m up is NED (2, -3, -1)
    assert rot.vec_w_to_ned(np.array([2.0, 3.0, 1.0])).tolist() == [2.0, -3.0, -1.0]


def test_leading_axes_are_vectorised_row_by_row():
    e = EULERS[:24].reshape(2, 3, 4, 3)
    m = rot.euler_to_rotmat(e)
    assert m.shape == (2, 3, 4, 3, 3)
    assert np.array_equal(m[1, 2, 3], rot.euler_to_rotmat(e[1, 2, 3]))
    assert np.array_equal(rot.rotmat_to_quat(m)[0, 1], rot.rotmat_to_quat(m[0, 1]))
