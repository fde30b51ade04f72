"""Gaussian RBF basis of the paper's neural approximators: only Ψ = ‖φ(Z)‖ + 1 is used
(docs/controller.md §2; the scheme adapts scalar bounds Θ̂, never weight vectors).

    φ_k(Z) = exp(−‖Z − c_k·1‖² / (κ·w²)),   c_k = linspace(−c_max, c_max, n_nodes),
    Ψ(Z)   = sqrt(Σ_k φ_k(Z)²) + 1          ∈ [1, 1 + √n_nodes]

κ (``divisor_factor``) is 1 by default (docs/controller.md §2 choice "/w²"); κ = 2 gives the "/(2w²)" reading.

Speed (per-tick code, CPython): with every centre on the diagonal c_k·1,
    ‖Z − c_k 1‖² = S2 − 2 c_k S1 + n c_k²,   S1 = Σ Z_j, S2 = Σ Z_j²,
so one pass over Z gives every distance. For equally spaced centres c_k = k·h the sum of
squares factorises into powers of r = exp(4 h S1/den) and g = exp(−2 h²/den):
    Σ_k φ_k² = exp(−2 S2/den) · Σ_k g^{n k²} r^k
which needs 3 exps instead of n_nodes. Products of exps have no cancellation; the only
hazard is overflow/underflow for huge |Z|, where the direct sum (exact, underflows to 0
gracefully) is used instead.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

_EXP_SAFE = 600.0  # |exponent| below which exp() neither overflows nor underflows to 0
_N_CACHED = 16     # input lengths n whose g-powers are precomputed per basis (per-tick speed)
_B_SAFE = _EXP_SAFE / 3.0  # bound on |4h S1/den|: r^3 = exp(3 b) stays finite and nonzero
_exp, _sqrt = math.exp, math.sqrt  # module-level aliases: one dict lookup fewer per call


@dataclass(frozen=True, slots=True)
class RbfBasis:
    """Equally spaced diagonal Gaussian centres.

    n_nodes:        number of nodes (odd, so that 0 is a centre) [-]
    centre_max:     c_max, centres span [−c_max, c_max] [unit of Z]
    width:          w [unit of Z]
    divisor_factor: κ in the exponent divisor κ·w² [-] (1: docs/controller.md §2 choice)
    """

    n_nodes: int = 7
    centre_max: float = 2.0
    width: float = 2.0
    divisor_factor: float = 1.0
    centres: tuple[float, ...] = field(init=False)
    _h: float = field(init=False)     # centre spacing
    _den: float = field(init=False)   # κ w²
    _half: int = field(init=False)    # (n_nodes − 1)/2
    _ka: float = field(init=False)    # 2/den
    _kb: float = field(init=False)    # 4h/den
    _kg: float = field(init=False)    # −2h²/den
    _fast: bool = field(init=False)   # 7 nodes: the 3-exp path applies
    _gpow: tuple[tuple[float, float, float], ...] = field(init=False)  # (g^n, g^4n, g^9n), n < _N_CACHED

    def __post_init__(self) -> None:
        if self.n_nodes < 1 or self.n_nodes % 2 == 0:
            raise ValueError(f"RbfBasis.n_nodes must be odd and >= 1, got {self.n_nodes}")
        if not (self.width > 0.0 and self.divisor_factor > 0.0 and self.centre_max >= 0.0):
            raise ValueError("RbfBasis: width and divisor_factor must be > 0, centre_max >= 0")
        half = (self.n_nodes - 1) // 2
        h = self.centre_max / half if half else 0.0
        object.__setattr__(self, "_half", half)
        object.__setattr__(self, "_h", h)
        object.__setattr__(self, "_den", self.divisor_factor * self.width * self.width)
        object.__setattr__(self, "centres", tuple(k * h for k in range(-half, half + 1)))
        den = self._den
        object.__setattr__(self, "_ka", 2.0 / den)
        object.__setattr__(self, "_kb", 4.0 * h / den)
        object.__setattr__(self, "_kg", -2.0 * h * h / den)
        object.__setattr__(self, "_fast", half == 3)
        object.__setattr__(self, "_gpow", tuple(_g_powers(self._kg, n) for n in range(_N_CACHED)))


def _g_powers(kg: float, n: int) -> tuple[float, float, float]:
    """(g^n, g^{4n}, g^{9n}) with g = exp(kg), kg = −2h²/den (module docstring), in the exact
    operation order of the uncached path so that cached and computed values are bit-identical."""
    g1 = math.exp(kg * n)
    g4 = g1 * g1
    g4 *= g4
    return g1, g4, g4 * g4 * g1


PAPER_RBF = RbfBasis()
"""The paper's basis: 7 nodes on linspace(−2, 2, 7), width 2, exponent /w² (docs/controller.md §2)."""


def psi_direct(basis: RbfBasis, n: int, s1: float, s2: float) -> float:
    """Ψ from the sums S1 = ΣZ, S2 = ΣZ² of an n-vector Z, one exp per node (reference path)."""
    k2 = -2.0 / basis._den
    acc = 0.0
    for c in basis.centres:
        d2 = s2 - 2.0 * c * s1 + n * c * c
        acc += math.exp(k2 * (d2 if d2 > 0.0 else 0.0))
    return math.sqrt(acc) + 1.0


def psi_from_sums(basis: RbfBasis, n: int, s1: float, s2: float) -> float:
    """Ψ = ‖φ(Z)‖ + 1 from n = len(Z), s1 = ΣZ_j, s2 = ΣZ_j² (3 exps; see module docstring)."""
    a = basis._ka * s2
    b = basis._kb * s1
    if a > _EXP_SAFE or b > _B_SAFE or b < -_B_SAFE or not basis._fast:
        return psi_direct(basis, n, s1, s2)
    # g^n, g^{4n}, g^{9n} with g = exp(−2h²/den): per-basis constants for n < _N_CACHED
    g1, g4, g9 = basis._gpow[n] if n < _N_CACHED else _g_powers(basis._kg, n)
    r = _exp(b)
    ri = 1.0 / r
    r2 = r * r
    ri2 = ri * ri
    poly = 1.0 + g1 * (r + ri) + g4 * (r2 + ri2) + g9 * (r2 * r + ri2 * ri)
    return _sqrt(_exp(-a) * poly) + 1.0


def psi(z_values: Sequence[float], basis: RbfBasis = PAPER_RBF) -> float:
    """Ψ(Z) = ‖φ(Z)‖ + 1 for the input vector Z given as a sequence of floats (docs/controller.md §2)."""
    s1 = 0.0
    s2 = 0.0
    for z in z_values:
        s1 += z
        s2 += z * z
    return psi_from_sums(basis, len(z_values), s1, s2)


def psi2(z0: float, z1: float, basis: RbfBasis = PAPER_RBF) -> float:
    """Ψ of the 2-vector (z0, z1), e.g. Ψ_{i,q2} = Ψ([x_{i,q1}, x_{i,q2}]) (docs/controller.md §2)."""
    return psi_from_sums(basis, 2, z0 + z1, z0 * z0 + z1 * z1)
