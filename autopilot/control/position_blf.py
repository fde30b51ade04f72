"""One axis of the outer (position) loop with the asymmetric time-varying barrier Lyapunov
function (docs/controller.md §8.2–§8.3, eqs. 26, 28–36).

Frame: world W, z up; axis n ∈ {x, y, z}. Per sample, with margins k_a, k_b > 0 (§8.1):

    s1  = η1 − y_d                                                            (26)
    ξ   = 1/(k_b² − s1²) if s1 > 0 else 1/(k_a² − s1²)                        (29)
    c̄   = sqrt((k̇_b/k_b)² + (k̇_a/k_a)² + Φ)                                  (31)
    Ψ1  = ‖φ([η1])‖ + 1,  T1 = tanh(ξ s1 Ψ1/ϖ1)                               (§2)
    a1  = ẏ_d − (c1 + c̄) s1 − Θ̂1 Ψ1 T1                                       (30)
    ȧ1  ≈ D(a1)            D = SMD (§3.1, eq. 34) or DSC filter (§3.2)
    s2  = η2 − a1                                                             (26)
    Ψ2  = ‖φ([η1, η2])‖ + 1,  T2 = tanh(s2 Ψ2/ϖ2),  Td = tanh(s2/ϖ2)
    u   = −m [c2 s2 + s2/2 − ȧ1 + d̂ Td + Θ̂2 Ψ2 T2 + ξ s1]                    (35)
    Θ̂1' = r1 ξ s1 Ψ1 T1 − σ1 Θ̂1,  d̂' = r̄ s2 Td − σ̄ d̂,  Θ̂2' = r2 s2 Ψ2 T2 − σ2 Θ̂2   (32, 36)

Variants (parameters, all off by default = the paper):
* ``use_dsc``: the DSC filter τ ȧ_f + a_f = a1 replaces only the derivative estimate
  (§8.5); ``dsc_classic_s2`` also sets s2 = η2 − a_f (classic DSC), with a_f the filter
  state of this sample before its update.
* ``accel_ff`` (§8.5): ȧ1 ≈ ÿ_d + D(a1 − ẏ_d), i.e. the reference acceleration is
  fed forward and only a1 − ẏ_d is differentiated (the SMD with ε = 0.2 cannot follow ÿ_d).
  With classic DSC s2 the filtered value is then a_f + ẏ_d.

Bounded barrier gain (``stiffness_max`` > 0; 0 = the paper): eq. (35)'s ξ s1 is a pure
stiffness on top of the linear terms, and a cascade whose total position stiffness
K = (c2 + ½)(c1 + c̄) + ξ passes the attitude loop's K_crit oscillates with growing amplitude
(docs/envelope_mechanism.md). With ``stiffness_max`` = K_crit (autopilot/control/outer_loop_stability.py)
ξ is used as min(ξ, K_crit − (c2 + ½)(c1 + c̄)) (floored at 0) in (30), (32) and (35): inside the
budget the law is the paper's; beyond it the barrier term is the largest spring the loop holds,
and at or beyond the barrier it stays finite (no runaway of the guard's clamped ξ). ``xi`` in
the output is the ξ used. With the bound, the spring's acceleration |ξ s1| in (35) is also
capped at ``spring_max_mps2`` (half of what the thrust and tilt limits can give on the axis):
after a large error (a vehicle pushed or started outside its envelope) the command then stays
inside the actuators' range, the linear regime the stiffness budget assumes, and the vehicle
returns at a bounded approach instead of saturating into a growing oscillation.

Barrier guard (§8.4): if |s1| ≥ the active margin (or a margin ≤ 0) the constraint is
violated; ``barrier_violated`` is set and the denominator of ξ is clamped to
``denom_min_m2`` > 0, so u stays finite. Margins in c̄ are floored at sqrt(denom_min_m2).

Normalised margin (output): margin_frac = min((k_b − s1)/k_b, (k_a + s1)/k_a), the distance
to the nearer barrier as a fraction of that side's margin: 1 on the reference, 0 on the
barrier, < 0 outside the envelope.

The differentiator is initialised on the first sample with that sample's input (ζ0(0) = a1(0),
ζ1(0) = 0, a_f(0) = a1(0); docs/controller.md §3.1, §13.2), so its first estimate is 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Union

from autopilot.control.dsc import DscParams, DscState, dsc_step
from autopilot.control.rbf import PAPER_RBF, RbfBasis, psi_from_sums
from autopilot.control.smd import SmdParams, SmdState

# Per-tick NamedTuple construction via tuple.__new__: same object as Cls(...), without the
# generated __new__'s extra Python call (~120 ns each on CPython 3.11).
_new = tuple.__new__


@dataclass(frozen=True, slots=True)
class BlfAxisParams:
    """Gains of one position axis (defaults are the paper's x axis, docs/controller.md §13.3).

    c1, c2 [1/s]; r1, r2, rbar: adaptation rates; sigma1, sigma2, sigmabar: leakages [1/s];
    varpi1, varpi2: tanh widths ϖ; phi: Φ inside c̄'s root [1/s²];
    smd: SMD gains (eq. 34); dsc: DSC time constant; use_dsc / dsc_classic_s2 / accel_ff:
    variants (module docstring); denom_min_m2: floor of ξ's denominator [m²];
    xi_bound: the bounded barrier gain is asked for (POS_XI_BOUND); stiffness_max: its K_crit
    [1/s²], and spring_max_mps2: the cap of |ξ s1| [m/s²], both set by the vehicle's
    configuration from its loop and limits (module docstring; 0 = off); rbf: Ψ basis.
    """

    c1: float = 10.0
    c2: float = 10.0
    r1: float = 0.1
    sigma1: float = 1.5
    r2: float = 0.1
    sigma2: float = 1.5
    rbar: float = 0.1
    sigmabar: float = 1.5
    varpi1: float = 0.02
    varpi2: float = 0.02
    phi: float = 0.1
    smd: SmdParams = field(default_factory=SmdParams)
    dsc: DscParams = field(default_factory=DscParams)
    use_dsc: bool = False
    dsc_classic_s2: bool = False
    accel_ff: bool = False
    denom_min_m2: float = 1e-6
    xi_bound: bool = False
    stiffness_max: float = 0.0
    spring_max_mps2: float = 0.0
    rbf: RbfBasis = PAPER_RBF
    k_floor_m: float = field(init=False)  # sqrt(denom_min_m2), floor of the margins in c̄ [m]

    def __post_init__(self) -> None:
        object.__setattr__(self, "k_floor_m", math.sqrt(self.denom_min_m2))


class BlfState(NamedTuple):
    """Adaptive estimates Θ̂1, Θ̂2, d̂ and the differentiator state (None before the first sample)."""

    theta1: float = 0.0
    theta2: float = 0.0
    d_hat: float = 0.0
    diff: Union[SmdState, DscState, None] = None


class BlfOutput(NamedTuple):
    """u_n [N]; s1 [m]; a1 [m/s]; s2 [m/s]; ξ [1/m²]; c̄ [1/s]; ȧ1 estimate [m/s²];
    margin_frac [-] (module docstring); barrier_violated."""

    u_n: float
    s1_m: float
    a1_mps: float
    s2_mps: float
    xi: float
    cbar: float
    a1_dot: float
    margin_frac: float
    barrier_violated: bool


def blf_step(p: BlfAxisParams, st: BlfState, eta1_m: float, eta2_mps: float, yd_m: float,
             yd_dot_mps: float, yd_ddot_mps2: float,
             margins: tuple[float, float, float, float], mass_kg: float,
             dt_s: float) -> tuple[BlfOutput, BlfState]:
    """One sample of the axis loop.

    eta1_m, eta2_mps: measured position [m] and velocity [m/s] on the axis
    yd_m, yd_dot_mps, yd_ddot_mps2: reference and its derivatives (ÿ_d used only if accel_ff)
    margins: (k_a, k_b, k̇_a, k̇_b) [m, m, m/s, m/s] as from ``Mission.margins``
    mass_kg: nominal mass m [kg];  dt_s: controller step [s]
    """
    ka, kb, ka_dot, kb_dot = margins
    s1 = eta1_m - yd_m
    # (29): one active side; guard at and beyond the barrier (§8.4)
    k = kb if s1 > 0.0 else ka
    denom = k * k - s1 * s1
    violated = k <= 0.0 or abs(s1) >= k
    denom_min = p.denom_min_m2
    if denom < denom_min:
        denom = denom_min
    xi = 1.0 / denom
    k_floor = p.k_floor_m
    ka_s = ka if ka > k_floor else k_floor
    kb_s = kb if kb > k_floor else k_floor
    margin_frac = min((kb - s1) / kb_s, (ka + s1) / ka_s)
    ra = ka_dot / ka_s
    rb = kb_dot / kb_s
    cbar = math.sqrt(rb * rb + ra * ra + p.phi)  # (31), square-root form
    if p.stiffness_max > 0.0:  # bounded barrier gain (module docstring)
        budget = p.stiffness_max - (p.c2 + 0.5) * (p.c1 + cbar)
        if xi > budget:
            xi = budget if budget > 0.0 else 0.0
    # (30): virtual control
    rbf = p.rbf
    theta1 = st.theta1
    psi1 = psi_from_sums(rbf, 1, eta1_m, eta1_m * eta1_m)
    xs1 = xi * s1
    t1 = math.tanh(xs1 * psi1 / p.varpi1)
    a1 = yd_dot_mps - (p.c1 + cbar) * s1 - theta1 * psi1 * t1
    # (34) or §3.2: derivative of a1
    accel_ff = p.accel_ff
    value = a1 - yd_dot_mps if accel_ff else a1
    diff = st.diff
    if p.use_dsc:
        if diff is None:
            diff = DscState(value)
        a_f = diff.filtered
        rate, diff = dsc_step(p.dsc, diff, value, dt_s)
    else:
        # SMD, eq. (34) in the docs/controller.md §3.1 discrete form (inlined for speed; same maths as smd.py)
        if diff is None:
            zeta0, zeta1 = value, 0.0
        else:
            zeta0, zeta1 = diff
        e = zeta0 - value
        smd = p.smd
        if e > 0.0:
            rate = zeta1 - smd.eps0 * math.sqrt(e)
            zeta1 -= dt_s * smd.eps1
        elif e < 0.0:
            rate = zeta1 + smd.eps0 * math.sqrt(-e)
            zeta1 += dt_s * smd.eps1
        else:
            rate = zeta1
        diff = _new(SmdState, (zeta0 + dt_s * rate, zeta1))
    if accel_ff:
        rate += yd_ddot_mps2
    if p.dsc_classic_s2 and p.use_dsc:
        s2 = eta2_mps - (a_f + yd_dot_mps if accel_ff else a_f)
    else:
        s2 = eta2_mps - a1
    # (35)
    psi2 = psi_from_sums(rbf, 2, eta1_m + eta2_mps, eta1_m * eta1_m + eta2_mps * eta2_mps)
    varpi2 = p.varpi2
    t2 = math.tanh(s2 * psi2 / varpi2)
    td = math.tanh(s2 / varpi2)
    d_hat, theta2 = st.d_hat, st.theta2
    spring = xs1  # the barrier's spring in (35), capped with the bound (module docstring)
    cap = p.spring_max_mps2
    if cap > 0.0 and (spring > cap or spring < -cap):
        spring = cap if spring > 0.0 else -cap
    u = -mass_kg * (p.c2 * s2 + 0.5 * s2 - rate + d_hat * td + theta2 * psi2 * t2 + spring)
    # (32), (36): forward Euler with this sample's values (§13.4)
    th1 = theta1 + dt_s * (p.r1 * xi * s1 * psi1 * t1 - p.sigma1 * theta1)
    dh = d_hat + dt_s * (p.rbar * s2 * td - p.sigmabar * d_hat)
    th2 = theta2 + dt_s * (p.r2 * s2 * psi2 * t2 - p.sigma2 * theta2)
    return (_new(BlfOutput, (u, s1, a1, s2, xi, cbar, rate, margin_frac, violated)),
            _new(BlfState, (th1, th2, dh, diff)))
