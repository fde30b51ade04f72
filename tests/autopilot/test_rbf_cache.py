"""The per-basis cache of g-powers in rbf.psi_from_sums changes no result.

Reference 1: the pre-cache formula, re-typed here (g1 = exp(kg n), g4 = (g1²)², g9 = g4² g1),
must agree bit for bit for every cached length n < 16. Reference 2: a straightforward numpy
Ψ = sqrt(Σ_k exp(−2‖Z − c_k 1‖²/w²)) + 1 for lengths on both sides of the cache bound.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.control.rbf import PAPER_RBF, RbfBasis, psi, psi_from_sums


def psi_uncached(basis: RbfBasis, n: int, s1: float, s2: float) -> float:
    a = 2.0 / basis._den * s2
    b = 4.0 * basis._h / basis._den * s1
    g1 = math.exp(-2.0 * basis._h * basis._h / basis._den * n)
    g4 = g1 * g1
    g4 *= g4
    g9 = g4 * g4 * g1
    r = math.exp(b)
    ri = 1.0 / r
    r2 = r * r
    ri2 = ri * ri
    poly = 1.0 + g1 * (r + ri) + g4 * (r2 + ri2) + g9 * (r2 * r + ri2 * ri)
    return math.sqrt(math.exp(-a) * poly) + 1.0


def psi_numpy(z: np.ndarray, width: float = 2.0) -> float:
    c = np.linspace(-2.0, 2.0, 7)
    d2 = ((z[None, :] - c[:, None]) ** 2).sum(axis=1)
    return float(np.sqrt(np.sum(np.exp(-2.0 * d2 / width ** 2))) + 1.0)


def test_cached_powers_are_bit_identical_to_the_uncached_formula():
    rng = np.random.default_rng(11)
    for _ in range(3000):
        n = int(rng.integers(1, 16))
        z = rng.normal(0.0, 1.0, n)
        s1, s2 = float(z.sum()), float((z * z).sum())
        assert psi_from_sums(PAPER_RBF, n, s1, s2) == psi_uncached(PAPER_RBF, n, s1, s2)


def test_long_inputs_beyond_the_cache_agree_with_numpy():
    rng = np.random.default_rng(12)
    for n in (1, 2, 5, 15, 16, 17, 30):
        for _ in range(50):
            z = rng.normal(0.0, 0.4, n)
            assert math.isclose(psi(list(z)), psi_numpy(z), rel_tol=1e-12, abs_tol=1e-15)
