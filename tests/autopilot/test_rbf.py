"""Ψ = ‖φ(Z)‖ + 1 of docs/controller.md §2 against an independent numpy implementation and hand values."""
import math

import numpy as np
import pytest

from autopilot.control.rbf import PAPER_RBF, RbfBasis, psi, psi2, psi_direct, psi_from_sums


def psi_numpy(z, n_nodes=7, c_max=2.0, width=2.0, kappa=1.0):
    """Straight re-derivation of docs/controller.md §2: one Gaussian per centre vector c_k·1."""
    z = np.asarray(z, dtype=float)
    centres = np.linspace(-c_max, c_max, n_nodes)
    phi = np.array([np.exp(-np.sum((z - c) ** 2) / (kappa * width ** 2)) for c in centres])
    return float(np.linalg.norm(phi) + 1.0)


def test_hand_value_at_origin():
    # Z = [0]: φ_k² = exp(−2 c_k²/4) = exp(−c_k²/2), c_k ∈ {0, ±2/3, ±4/3, ±2}
    expected = math.sqrt(1.0 + 2.0 * (math.exp(-2.0 / 9.0) + math.exp(-8.0 / 9.0) + math.exp(-2.0))) + 1.0
    assert psi([0.0]) == pytest.approx(expected, rel=1e-14)
    # by hand: e^(−2/9) = 0.80074, e^(−8/9) = 0.41111, e^(−2) = 0.13534 → √3.69437 + 1 = 2.92208
    assert expected == pytest.approx(2.92208, abs=1e-5)


def test_hand_value_on_a_centre_two_inputs():
    # Z = (2/3, 2/3): ‖Z − c1‖² = 2 (2/3 − c)², nodes at distance Δ = j·2/3 give exp(−2·2Δ²/4)
    d = [(2 / 3 - c) for c in (-2, -4 / 3, -2 / 3, 0, 2 / 3, 4 / 3, 2)]
    expected = math.sqrt(sum(math.exp(-2 * 2 * x * x / 4) for x in d)) + 1.0
    assert psi([2 / 3, 2 / 3]) == pytest.approx(expected, rel=1e-14)
    assert psi2(2 / 3, 2 / 3) == pytest.approx(expected, rel=1e-14)


def test_matches_numpy_over_random_inputs_including_far_field():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        n = int(rng.integers(1, 7))
        scale = float(rng.choice([0.3, 1.0, 3.0, 30.0]))
        z = list(rng.normal(0.0, scale, size=n))
        ref = psi_numpy(z)
        assert psi(z) == pytest.approx(ref, rel=1e-12, abs=1e-15)
        s1, s2 = sum(z), sum(x * x for x in z)
        assert psi_direct(PAPER_RBF, n, s1, s2) == pytest.approx(ref, rel=1e-12, abs=1e-15)


def test_divisor_factor_two_is_the_2w2_reading():
    basis = RbfBasis(divisor_factor=2.0)
    rng = np.random.default_rng(1)
    for _ in range(200):
        z = list(rng.normal(0.0, 1.5, size=3))
        assert psi(z, basis) == pytest.approx(psi_numpy(z, kappa=2.0), rel=1e-12)
        assert psi(z, basis) != pytest.approx(psi_numpy(z, kappa=1.0), rel=1e-6)


def test_other_node_counts_use_the_direct_path_correctly():
    basis = RbfBasis(n_nodes=5, centre_max=1.0, width=0.5)
    rng = np.random.default_rng(2)
    for _ in range(200):
        z = list(rng.normal(0.0, 1.0, size=2))
        assert psi(z, basis) == pytest.approx(psi_numpy(z, 5, 1.0, 0.5), rel=1e-12, abs=1e-15)


def test_bounds_one_to_one_plus_sqrt7():
    rng = np.random.default_rng(3)
    vals = [psi(list(rng.uniform(-5, 5, size=int(rng.integers(1, 5))))) for _ in range(3000)]
    assert min(vals) >= 1.0
    assert max(vals) < 1.0 + math.sqrt(7.0)
    assert psi([1e6]) == 1.0 and psi([-1e6, 3.0]) == 1.0      # far from every centre
    for c in PAPER_RBF.centres:                               # on a centre one node is exactly 1
        assert psi([c, c, c]) >= 2.0


def test_rejects_even_node_count():
    with pytest.raises(ValueError):
        RbfBasis(n_nodes=6)


def test_from_sums_equals_sequence_form():
    assert psi_from_sums(PAPER_RBF, 3, 0.6, 0.14) == pytest.approx(psi([0.1, 0.2, 0.3]), rel=1e-15)
