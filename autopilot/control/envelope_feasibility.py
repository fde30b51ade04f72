"""Can this vehicle hold this envelope? The upload and arming check of a cascade vehicle
(docs/envelope_mechanism.md).

Per axis n and instant t of the helix (every ``SCAN_STEP_S``), with the vehicle's own gains and
loop rates, at the tighter side's margin k(t) = min(k_a, k_b):

    K_req(t) = (c2 + ½)(c1 + c̄(t)) + 1/k(t)²       the position stiffness the paper's law asks
                                                     for on the reference (ξ at s1 = 0, eq. 29)
    K_crit   = critical_stiffness(c2, T_outer, ATT_C1)   what the cascade holds (outer_loop_stability.py)

* Paper barrier (POS_XI_BOUND 0): the envelope is refused where K_req > K_crit (docs/controller.md §8.6's
  rule, sampled): the loop cannot hold it (docs/envelope_mechanism.md: a constant margin whose
  K_req passes K_crit diverges). The reason names the margin, the time, both stiffnesses and
  what makes it feasible (the bound, or the margin at which K_req = K_crit).
* Bounded barrier (POS_XI_BOUND 1): the loop is stable at any margin; what it cannot do is keep
  the error below the margin. Against an equivalent disturbance acceleration POS_DIST_ACC [m/s²]
  the error on the reference is POS_DIST_ACC / K_eff with K_eff = min(K_req, K_crit): a margin at
  or below it is refused, with the margin the loop needs. The default 1.0 m/s² is measured, not
  modelled: the flight scenarios' gusts, noise and up to 3 m/s of mean wind put 14-25 mm of
  error into the tightest instants (≈ 1.0 m/s² / K_crit; missions/sweeps/tight_envelopes_below.yaml).

On the raw feed the vehicle flies on its estimate, and the truth's error is the control error
plus the estimator's: ``estimation_error_m`` (per axis) is added to what a margin must exceed —
the bounded barrier's disturbance error, and for the paper barrier the margin itself. The
autopilot passes the 1-sigma position noise its estimator assumes at its floors
(``estimation_error_bound_m``: EKF2_GPS_P_NOISE horizontally, the barometer's per-sample height
noise vertically); 0 on the state feed.

The paper's decoupled mode is not checked: its position loop drives the model (24) directly,
there is no attitude loop in between.
"""
from __future__ import annotations

import math

from autopilot.control.outer_loop_stability import attitude_bandwidth_rps, critical_stiffness
from autopilot.params.vehicle_params import ControllerParams
from contracts.mission import Mission

#: the scan step over the helix [s] (the paper's tightest instants last tenths of a second)
SCAN_STEP_S = 0.01
AXES = ("x", "y", "z")


def estimation_error_bound_m(gps_pos_noise_min_m: float, baro_noise_m: float) -> tuple[float, float, float]:
    """The per-axis position error the check allows the raw feed's estimator (module docstring)."""
    return gps_pos_noise_min_m, gps_pos_noise_min_m, baro_noise_m


def envelope_problem(mission: Mission, params: ControllerParams, dt_outer_s: float,
                     estimation_error_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str | None:
    """None if the vehicle (``params``, outer-loop period ``dt_outer_s``) can hold ``mission``'s
    envelope, else one line saying why and what would make it feasible (module docstring);
    ``estimation_error_m``: the estimator's error bound per axis (0: the state feed)."""
    bandwidth = attitude_bandwidth_rps(params.attitude)
    disturbance = params.disturbance_mps2
    steps = int(mission.helix.duration_s / SCAN_STEP_S) + 1
    for n, ax in enumerate(AXES):
        p = params.position[n]
        e_est = estimation_error_m[n]
        name = ax.upper()
        try:
            k_crit = critical_stiffness(p.c2, dt_outer_s, bandwidth)
        except ValueError as err:
            return f"{ax}: {err}: lower POS_C2_{name} or raise ATT_C1_R/P"
        worst = None  # (excess, t, k, K_req, base, K_eff) of the worst instant
        for j in range(steps):
            t = j * SCAN_STEP_S
            ka, kb, ka_dot, kb_dot = mission.margins(n, t)
            k = min(ka, kb)
            if k <= 0.0:
                continue  # check_mission refuses an envelope that does not contain its reference
            cbar = math.sqrt((ka_dot / ka) ** 2 + (kb_dot / kb) ** 2 + p.phi)
            base = (p.c2 + 0.5) * (p.c1 + cbar)
            k_req = base + 1.0 / (k * k)
            k_eff = min(k_req, max(k_crit, base))  # the stiffness the bounded barrier uses
            excess = (disturbance / k_eff + e_est - k if p.xi_bound else
                      max(k_req - k_crit, (e_est - k) * 1e6 if e_est > 0.0 else -1.0))
            if excess > 0.0 and (worst is None or excess > worst[0]):
                worst = (excess, t, k, k_req, base, k_eff)
        if worst is None:
            continue
        _, t, k, k_req, base, k_eff = worst
        loop = (f"ATT_C1 {bandwidth:g} rad/s, POS_C2_{name} {p.c2:g} 1/s, outer loop {1.0 / dt_outer_s:g} Hz")
        est = f" plus its estimator's {e_est * 1e3:.0f} mm" if e_est > 0.0 else ""
        if p.xi_bound:
            need = disturbance / k_eff + e_est
            return (f"{ax}: the {k * 1e3:.1f} mm margin at t = {t:.2f} s is below the {need * 1e3:.1f} mm this vehicle "
                    f"holds against POS_DIST_ACC {disturbance:g} m/s^2 (stiffness {k_eff:.0f} "
                    f"1/s^2; {loop}){est}: widen it to more than {need * 1e3:.1f} mm")
        if k <= e_est:
            return (f"{ax}: the {k * 1e3:.1f} mm margin at t = {t:.2f} s is within this vehicle's estimator error "
                    f"({e_est * 1e3:.0f} mm): widen it to more than {e_est * 1e3:.0f} mm")
        room = k_crit - base
        fix = (f"set POS_XI_BOUND 1 or widen it to at least {1.0 / math.sqrt(room):.3f} m" if room > 0.0
               else f"set POS_XI_BOUND 1, or lower POS_C1_{name}/POS_C2_{name}")
        return (f"{ax}: the {k:.3f} m margin at t = {t:.2f} s needs a position stiffness of {k_req:.0f} 1/s^2, "
                f"above the {k_crit:.0f} 1/s^2 this vehicle's cascade holds ({loop}): {fix}")
    return None
