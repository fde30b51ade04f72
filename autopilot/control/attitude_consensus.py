"""One channel (i, q) of the distributed attitude-consensus backstepping; paper eqs. (7), (10)–(12),
(15), (19) and the auxiliary system; docs/controller.md §4, §5.

Per-sample order of docs/controller.md §5.5, split in two calls so that the trigger sits in between:

    out = attitude_channel_step(p, st, z1, psi1, y, x2, gain_sum, dt)   # … → ω
    theta, fired = trigger.trigger_step(tp, theta, out.omega, first)           # ϑ
    u = saturation.sat(theta, p.u_n)                                           # applied
    st = attitude_channel_commit(p, out.pending, theta_or_applied, dt)         # ħ update

``step`` computes α1, η, z2, Ψ2, α2, ω and ``pending``: the state with every law that does
not depend on ϑ (Θ̂1, Θ̂2, d̂, ζ0, ζ1) already forward-Euler advanced with this sample's values
(docs/controller.md §13.4). ``commit`` advances ħ with the held (or the mixer's applied, §10.2) ϑ. The result
is exactly "compute ω → trigger → apply → Euler-update everything with this sample's values".

Formulas (z1 is computed by the caller, see ``consensus_error``; G = d̄_i + b_i):
    Ψ1 = Ψ(Z_{i,q1}) (given),  T1 = tanh(z1 Ψ1/ϖ1)
    α1 = −(c1 z1 + Θ̂1 Ψ1 T1)/G − ħ  [+ ŷ̇_{i,0}  if ref_rate_feedforward, docs/controller.md §5.6]   (10)
    η  = SMD output on α1 (eq. 12; ζ0(0) = α1(0), ζ1(0) = 0)
    z2 = x2 − α1 − ħ                                                                     (7)
    Ψ2 = Ψ([y, x2]),  T2 = tanh(z2 Ψ2/ϖ2),  Tz = tanh(z2/ϖ2)
    α2 = (c2 + 1) z2 + G z1 + ħ − η + Θ̂2 Ψ2 T2 + d̂ Tz                                 (19)
    ω  = −(1 + λ)(α2 tanh(z2 α2/ϖ2) + μ̄ tanh(z2 μ̄/ϖ2))                                (15)
    dΘ̂1/dt = r1 z1 Ψ1 T1 − σ1 Θ̂1   (11);   dΘ̂2/dt = r2 z2 Ψ2 T2 − σ2 Θ̂2   (19)
    dd̂/dt  = r̄ z2 Tz − σ̄ d̂        (19);   dħ/dt  = −ħ + ρ(ϑ) − ϑ           (§4)
By construction z2·ω ≤ 0.

Units: angles [rad], rates [rad/s], ω, ϑ, u [rad/s²] (channel inputs u = U/J, eq. 6).
Performance: Python floats and ``math`` only; ~3 µs per step + commit in CPython 3.11.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

from autopilot.control.rbf import PAPER_RBF, RbfBasis, psi_from_sums

# Per-tick NamedTuple construction via tuple.__new__: same object as Cls(...), without the
# generated __new__'s extra Python call (~120 ns each on CPython 3.11).
_new = tuple.__new__


def mu_bar_default(mu: float, lam: float) -> float:
    """μ̄ = 1.2·μ/(1 − λ), the docs/controller.md §5.4 choice satisfying μ̄ > μ/(1 − λ)."""
    return 1.2 * mu / (1.0 - lam)


@dataclass(frozen=True, slots=True)
class AttitudeChannelParams:
    """Gains of one channel (the paper's names, docs/controller.md §13.3; the paper's values in brackets for UAV1 roll).

    c1, c2:           backstepping gains c_{i,q1} [1/s] (2), c_{i,q2} [1/s] (2)
    r1, sigma1:       Θ̂1 law gain, leakage [1/s] (0.1, 100)
    r2, sigma2:       Θ̂2 law gain, leakage (0.1, 80)
    r_bar, sigma_bar: d̂ law gain, leakage (0.01, 20)
    varpi1, varpi2:   tanh smoothing widths ϖ_{i,q1}, ϖ_{i,q2} (0.1, 0.1)
    lam:              λ_i of the trigger, also in (15) [-] (0.8)
    mu_bar:           μ̄_i of (15) [rad/s²]; see ``mu_bar_default`` (0.3)
    eps0, eps1:       SMD gains ε_{i,q20}, ε_{i,q21} (0.2, 0.2)
    u_n:              saturation level u_{i,qN} [rad/s²] (40)
    rbf:              basis of Ψ1, Ψ2
    ref_rate_feedforward: add the SMD estimate of ẏ_{i,0,q} to α1 (docs/controller.md §5.6; off = paper)
    ff_eps0, ff_eps1: gains of that reference SMD
    """

    c1: float
    c2: float
    r1: float
    sigma1: float
    r2: float
    sigma2: float
    r_bar: float
    sigma_bar: float
    varpi1: float
    varpi2: float
    lam: float
    mu_bar: float
    eps0: float
    eps1: float
    u_n: float
    rbf: RbfBasis = PAPER_RBF
    ref_rate_feedforward: bool = False
    ff_eps0: float = 3.0
    ff_eps1: float = 4.0

    def __post_init__(self) -> None:
        for name in ("varpi1", "varpi2", "u_n", "mu_bar"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"AttitudeChannelParams.{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 < self.lam < 1.0:
            raise ValueError(f"AttitudeChannelParams.lam must be in (0, 1), got {self.lam}")


class AttitudeChannelState(NamedTuple):
    """Controller state of one channel; ``AttitudeChannelState()`` is the initial state.

    theta1, theta2: Θ̂_{i,q1}, Θ̂_{i,q2} [-]
    dhat:           d̂_{i,q} [rad/s²]
    hbar:           ħ_{i,q}, auxiliary anti-windup state [rad/s]
    zeta0, zeta1:   SMD on α1: ζ0 [rad/s], ζ1 [rad/s²]
    ref_zeta0, ref_zeta1: SMD on y_{i,0,q} (feed-forward only): [rad], [rad/s]
    started:        False until the first step (which initialises the SMDs, docs/controller.md §3.1)
    """

    theta1: float = 0.0
    theta2: float = 0.0
    dhat: float = 0.0
    hbar: float = 0.0
    zeta0: float = 0.0
    zeta1: float = 0.0
    ref_zeta0: float = 0.0
    ref_zeta1: float = 0.0
    started: bool = False


class AttitudeChannelOutput(NamedTuple):
    """Signals of one sample. ``pending`` must be passed to ``attitude_channel_commit``."""

    omega: float     # ω, intermediate continuous control (15) [rad/s²]
    alpha1: float    # α_{i,q1} [rad/s]
    eta: float       # η_{i,q20} ≈ α̇1 [rad/s²]
    z2: float        # z_{i,q2} [rad/s]
    alpha2: float    # α_{i,q2} [rad/s²]
    psi1: float      # Ψ_{i,q1} [-]
    psi2: float      # Ψ_{i,q2} [-]
    ref_rate: float  # ŷ̇_{i,0,q} feed-forward actually added to α1 (0 when off) [rad/s]
    pending: AttitudeChannelState


def consensus_error(a_row: Sequence[float], b_i: float, e_i: float, e_neighbours: Sequence[float]) -> float:
    """z_{i,q1} = Σ_m a_{i,m}(e_i − e_m) + b_i e_i  (docs/controller.md §5.1), e = y − y_{i,0} [rad].

    ``a_row`` and ``e_neighbours`` are aligned: either the full row of A (a_ii = 0, own entry
    ignored) or only the in-neighbours' weights and errors.
    """
    z = b_i * e_i
    for a, e_m in zip(a_row, e_neighbours, strict=True):
        z += a * (e_i - e_m)
    return z


def consensus_error_paper(a_row: Sequence[float], b_i: float, y_i: float,
                          y_neighbours: Sequence[float], y0: float) -> float:
    """z_{i,q1} = Σ_m a_{i,m}(y_i − y_m) + b_i(y_i − y_{q0})  (eq. 7) [rad]."""
    z = b_i * (y_i - y0)
    for a, y_m in zip(a_row, y_neighbours, strict=True):
        z += a * (y_i - y_m)
    return z


def attitude_channel_step(p: AttitudeChannelParams, s: AttitudeChannelState, z1: float,
                          psi1: float, y_rad: float, x2_rps: float,
                          gain_sum: float, dt_s: float, y_ref_rad: float = 0.0) -> AttitudeChannelOutput:
    """Compute ω for one channel and the pending state (see module docstring).

    z1:          consensus error z_{i,q1} (eq. 7 or docs/controller.md §5.1) [rad]
    psi1:        Ψ_{i,q1} = Ψ(Z_{i,q1}) = rbf.psi(Z, p.rbf), Z = [y_i, y_m for in-neighbours, y_{q0} if
                 b_i > 0] (docs/controller.md §2) [-]; the caller builds Z (it owns the neighbour data)
    y_rad:       own angle x_{i,q1} [rad];  x2_rps: own rate x_{i,q2} [rad/s]
    gain_sum:    d̄_i + b_i > 0 [-]
    dt_s:        controller step [s]
    y_ref_rad:   own attitude reference y_{i,0,q}, used only with ref_rate_feedforward [rad]
    """
    tanh = math.tanh
    theta1, theta2, dhat, hbar, zeta0, zeta1, rz0, rz1, started = s
    # Step 1, eq. (10)
    zp1 = z1 * psi1
    t1 = tanh(zp1 / p.varpi1)
    alpha1 = -(p.c1 * z1 + theta1 * psi1 * t1) / gain_sum - hbar
    # Optional own-reference-rate feed-forward (docs/controller.md §5.6): SMD on y_{i,0,q}, eq. (12) form
    ref_rate = 0.0
    if p.ref_rate_feedforward:
        if not started:
            rz0 = y_ref_rad
            rz1 = 0.0
        er = rz0 - y_ref_rad
        if er > 0.0:
            ref_rate = rz1 - p.ff_eps0 * math.sqrt(er)
            rz1 -= dt_s * p.ff_eps1
        elif er < 0.0:
            ref_rate = rz1 + p.ff_eps0 * math.sqrt(-er)
            rz1 += dt_s * p.ff_eps1
        else:
            ref_rate = rz1
        rz0 += dt_s * ref_rate
        alpha1 += ref_rate
    # SMD on α1, eq. (12), docs/controller.md §3.1 discrete form (inlined for speed; same maths as smd.py)
    if not started:
        zeta0 = alpha1
        zeta1 = 0.0
    ea = zeta0 - alpha1
    if ea > 0.0:
        eta = zeta1 - p.eps0 * math.sqrt(ea)
        zeta1 -= dt_s * p.eps1
    elif ea < 0.0:
        eta = zeta1 + p.eps0 * math.sqrt(-ea)
        zeta1 += dt_s * p.eps1
    else:
        eta = zeta1
    # Step 2, eqs. (7), (19), (15)
    z2 = x2_rps - alpha1 - hbar
    psi2 = psi_from_sums(p.rbf, 2, y_rad + x2_rps, y_rad * y_rad + x2_rps * x2_rps)
    varpi2 = p.varpi2
    zp2 = z2 * psi2
    t2 = tanh(zp2 / varpi2)
    tz = tanh(z2 / varpi2)
    alpha2 = ((p.c2 + 1.0) * z2 + gain_sum * z1 + hbar - eta
              + theta2 * psi2 * t2 + dhat * tz)
    mu_bar = p.mu_bar
    omega = -(1.0 + p.lam) * (alpha2 * tanh(z2 * alpha2 / varpi2) + mu_bar * tanh(z2 * mu_bar / varpi2))
    # Forward-Euler update of the ϑ-independent laws with this sample's values (eqs. 11, 12, 19)
    pending = _new(AttitudeChannelState, (
        theta1 + dt_s * (p.r1 * zp1 * t1 - p.sigma1 * theta1),
        theta2 + dt_s * (p.r2 * zp2 * t2 - p.sigma2 * theta2),
        dhat + dt_s * (p.r_bar * z2 * tz - p.sigma_bar * dhat),
        hbar,
        zeta0 + dt_s * eta,
        zeta1,
        rz0,
        rz1,
        True,
    ))
    return _new(AttitudeChannelOutput, (omega, alpha1, eta, z2, alpha2, psi1, psi2, ref_rate, pending))


def attitude_channel_commit(p: AttitudeChannelParams, pending: AttitudeChannelState,
                            vartheta: float, dt_s: float) -> AttitudeChannelState:
    """Finish the sample: ħ += dt·(−ħ + ρ(ϑ) − ϑ) with the held/applied ϑ [rad/s²] (§4)."""
    theta1, theta2, dhat, hbar, zeta0, zeta1, rz0, rz1, started = pending
    u_n = p.u_n
    hbar += dt_s * (-hbar + u_n * math.tanh(vartheta / u_n) - vartheta)
    return _new(AttitudeChannelState, (theta1, theta2, dhat, hbar, zeta0, zeta1, rz0, rz1, started))
