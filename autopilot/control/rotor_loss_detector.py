"""Which rotor stopped delivering: a residual detector on what the autopilot knows
(docs/rotor_failure.md §4).

Inputs per exchange: the rotor commands the autopilot sent (normalised c_r ∈ [0, 1]) and the
measured body rates ω [rad/s] in B. No oracle: the plant's failure state is never read.

1. **Rotor model.** The commands map to speeds as the plant's rotors do,
   Ω_cmd = Ω_min + c (Ω_max − Ω_min), through the airframe's motor lag τ, discretised exactly
   over the exchange period: Ω̂ ← Ω̂ + (1 − e^(−dt/τ)) (Ω_cmd − Ω̂). The command of exchange k
   acts over the interval [k, k+1].
2. **Residual.** Over each interval, the angular acceleration the commands predict,
   α̂ = J⁻¹ (M(ŵ) − ω × J ω − G_a + D) with M the torque rows of the mixing matrix, ŵ the mean
   of Ω̂² at the interval's ends, G_a and D the gyroscopic and damping torques of eq. (1)
   (D with Θ̇ ≈ ω), against the measured one, (ω_{k+1} − ω_k)/dt; the residual
   r = α_meas − α̂ [rad/s²] is low-pass filtered with time constant ``filter_s``.
3. **Attribution.** A rotor r whose squared speed is off its model by δw_r leaves the residual
   δw_r d_r with d_r = J⁻¹ (torque column r). For every rotor the least-squares δw_r of the
   filtered residual along d_r and what is left unexplained are computed; the candidate is the
   rotor with a deficit (δw_r < 0) whose fit leaves least. (On an alternating hexa the columns
   of opposite rotors are exact negatives: only the sign tells a weak rotor from a strong
   opposite one, and a deficit is taken.)
4. **Decision.** A candidate counts when the filtered residual exceeds ``threshold_radps2``,
   its fit explains it (unexplained part below ``FIT_FRACTION`` of it) and more than
   ``LOSS_FRACTION`` of its modelled ŵ_r is missing. The same candidate for ``confirm_s`` in a
   row latches the detection: the rotor, and OFF when less than ``OFF_REMAINING`` of its
   modelled ŵ remains, else STUCK (it delivers less than commanded).

Run it airborne only (``RotorLossDetector.reset`` at take-off): on the ground the vehicle
cannot turn, so any torque the commands make is a residual.

The body-rate difference is the noisy part: with rate noise σ per exchange the raw residual
has σ √2 / dt per axis (2.1 rad/s² for 0.003 rad/s at 500 Hz); losing a rotor of ``hexa_2kg``
at hover leaves about 33 rad/s² in roll/pitch. The measured specific force (velocity
differences) is not used: 0.02 m/s of velocity noise at 500 Hz is 14 m/s² per difference
against the 1.6 m/s² a lost rotor takes from the thrust.

The core (``detector_step``) is a function of float64 arrays with its state in one array, a
numba-friendly form (scalar loops, no Python objects); ``RotorLossDetector`` is the shell that
builds the arrays from an airframe and calls the core compiled by ``numba.njit`` (tested equal
to the plain function).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from contracts.airframe import Airframe

FIT_FRACTION = 0.35       # the fit must leave less than this share of |r| unexplained
LOSS_FRACTION = 0.5       # more than this share of the modelled ŵ_r missing
OFF_REMAINING = 0.25      # below this share of ŵ_r remaining: OFF, else STUCK

DETECT_NONE, DETECT_OFF, DETECT_STUCK = 0, 1, 2

# state array layout
S_OMEGA_HAT = 0      # 6: modelled rotor speeds [rad/s]
S_CMD = 6            # 6: the command acting over the present interval [-]
S_RATE = 12          # 3: the last measured body rates [rad/s]
S_RES = 15           # 3: filtered residual [rad/s²]
S_STARTED = 18       # 1 once a first rate has been seen
S_CAND = 19          # candidate rotor (−1 none)
S_COUNT = 20         # exchanges in a row with that candidate
S_ROTOR = 21         # latched rotor (−1 none)
S_KIND = 22          # latched kind (DETECT_*)
S_REMAINING = 23     # the candidate's remaining share of ŵ at the last exchange
S_SIZE = 24


class DetectorArrays(NamedTuple):
    """Airframe-derived arrays of ``detector_step``.

    torque_per_w: (3, 6) torque rows of the mixing matrix [N·m per (rad/s)²]
    inertia:      (3,) J [kg·m²]
    signature:    (3, 6) d_r = J⁻¹ torque column r [rad/s² per (rad/s)²]
    spin:         (6,) spin signs (+1 clockwise seen from above)
    limits:       (11,) Ω_min, Ω_max [rad/s], lag 1 − e^(−dt/τ), dt [s], low-pass weight,
                  threshold [rad/s²], confirm count [exchanges], J_r [kg·m²], d_φ, d_θ, d_ψ
                  [N·m·s/rad]
    """

    torque_per_w: np.ndarray
    inertia: np.ndarray
    signature: np.ndarray
    spin: np.ndarray
    limits: np.ndarray


def detector_arrays(af: Airframe, dt_s: float, filter_s: float = 0.03, threshold_radps2: float = 6.0,
                    confirm_s: float = 0.03) -> DetectorArrays:
    """The arrays for an exchange period ``dt_s`` [s]; the defaults are the values the tests
    fly (docs/rotor_failure.md §4)."""
    if af.n_rotors != 6:
        raise ValueError(f"rotor loss detector: needs 6 rotors, airframe '{af.name}' has {af.n_rotors}")
    if not (dt_s > 0.0 and filter_s > 0.0 and threshold_radps2 > 0.0 and confirm_s >= 0.0):
        raise ValueError("rotor loss detector: dt_s, filter_s and threshold_radps2 must be > 0, confirm_s >= 0")
    torque = np.ascontiguousarray(af.mixing_matrix()[1:4])
    inertia = np.array(af.inertia_kgm2, float)
    tau = af.motor_time_constant_s
    lag = 1.0 - math.exp(-dt_s / tau) if tau > 0.0 else 1.0
    limits = np.array([af.rotor_speed_min_radps, af.rotor_speed_max_radps, lag, dt_s,
                       dt_s / (filter_s + dt_s), threshold_radps2, max(1.0, round(confirm_s / dt_s)),
                       af.rotor_inertia_kgm2, *af.damping_torque_coeff_nmsprad])
    return DetectorArrays(torque, inertia, np.ascontiguousarray(torque / inertia[:, None]), af.spins(), limits)


def new_detector_state(omega_min_rps: float) -> np.ndarray:
    """A fresh state: rotors modelled at idle, nothing seen, nothing detected."""
    s = np.zeros(S_SIZE)
    s[S_OMEGA_HAT:S_OMEGA_HAT + 6] = omega_min_rps
    s[S_CAND] = -1.0
    s[S_ROTOR] = -1.0
    return s


def detector_step(torque_per_w, inertia, signature, spin, limits, state, omega_b_rps, command):
    """One exchange: the rates measured now close the interval the stored command acted over;
    then ``command`` (6,) becomes the command of the next interval. Returns the latched rotor
    index (0-based, −1 while none). The kind ``state[S_KIND]`` is set at the latch and kept up to
    date after it from what the latched rotor still delivers (a rotor that is cut reads STUCK
    while it spins down, OFF once less than ``OFF_REMAINING`` of its modelled ŵ is left)."""
    om_min = limits[0]
    om_span = limits[1] - limits[0]
    lag = limits[2]
    dt = limits[3]
    weight = limits[4]
    threshold = limits[5]
    confirm = limits[6]
    j_r = limits[7]
    if state[S_STARTED] > 0.0:
        # the rotor model over the interval, and the mean squared speed
        w_mean = np.empty(6)
        omega_bar = 0.0          # net rotor speed along +z_B, −Σ spin_r Ω_r (mean over the interval)
        for r in range(6):
            c = state[S_CMD + r]
            c = 0.0 if c < 0.0 else (1.0 if c > 1.0 else c)
            om0 = state[S_OMEGA_HAT + r]
            om1 = om0 + lag * (om_min + c * om_span - om0)
            state[S_OMEGA_HAT + r] = om1
            w_mean[r] = 0.5 * (om0 * om0 + om1 * om1)
            omega_bar -= spin[r] * 0.5 * (om0 + om1)
        # the angular acceleration the commands predict, and the measured one
        wx = 0.5 * (state[S_RATE] + omega_b_rps[0])
        wy = 0.5 * (state[S_RATE + 1] + omega_b_rps[1])
        wz = 0.5 * (state[S_RATE + 2] + omega_b_rps[2])
        jx, jy, jz = inertia[0], inertia[1], inertia[2]
        # ω × J ω, the rotors' gyroscopic torque G_a = J_r Ω̄ (ωy, −ωx, 0) and the damping
        # D = diag(d) Θ̇ with Θ̇ ≈ ω (small angles: the detector has no attitude)
        other = (-(wy * jz * wz - wz * jy * wy) - j_r * omega_bar * wy + limits[8] * wx,
                 -(wz * jx * wx - wx * jz * wz) + j_r * omega_bar * wx + limits[9] * wy,
                 -(wx * jy * wy - wy * jx * wx) + limits[10] * wz)
        for a in range(3):
            m = 0.0
            for r in range(6):
                m += torque_per_w[a, r] * w_mean[r]
            pred = (m + other[a]) / inertia[a]
            meas = (omega_b_rps[a] - state[S_RATE + a]) / dt
            state[S_RES + a] += weight * ((meas - pred) - state[S_RES + a])
        r0, r1, r2 = state[S_RES], state[S_RES + 1], state[S_RES + 2]
        latched = int(state[S_ROTOR])
        if latched >= 0:
            # after the latch: keep estimating what the rotor still delivers (OFF or STUCK)
            d0, d1, d2 = signature[0, latched], signature[1, latched], signature[2, latched]
            dw = (d0 * r0 + d1 * r1 + d2 * r2) / (d0 * d0 + d1 * d1 + d2 * d2)
            om = state[S_OMEGA_HAT + latched]
            state[S_REMAINING] = (om * om + dw) / (om * om)
            state[S_KIND] = DETECT_OFF if state[S_REMAINING] < OFF_REMAINING else DETECT_STUCK
        else:
            # the rotor whose deficit explains the filtered residual best
            size2 = r0 * r0 + r1 * r1 + r2 * r2
            best = -1
            best_left = 0.0
            best_dw = 0.0
            for r in range(6):
                d0, d1, d2 = signature[0, r], signature[1, r], signature[2, r]
                dw = (d0 * r0 + d1 * r1 + d2 * r2) / (d0 * d0 + d1 * d1 + d2 * d2)
                if dw >= 0.0:
                    continue
                e0, e1, e2 = r0 - dw * d0, r1 - dw * d1, r2 - dw * d2
                left = e0 * e0 + e1 * e1 + e2 * e2
                if best < 0 or left < best_left:
                    best = r
                    best_left = left
                    best_dw = dw
            candidate = -1
            if best >= 0 and size2 > threshold * threshold and best_left < FIT_FRACTION * FIT_FRACTION * size2:
                om = state[S_OMEGA_HAT + best]
                w_model = om * om
                if -best_dw > LOSS_FRACTION * w_model:
                    candidate = best
                    state[S_REMAINING] = (w_model + best_dw) / w_model
            if candidate >= 0 and candidate == state[S_CAND]:
                state[S_COUNT] += 1.0
            else:
                state[S_CAND] = candidate
                state[S_COUNT] = 1.0 if candidate >= 0 else 0.0
            if candidate >= 0 and state[S_COUNT] >= confirm:
                state[S_ROTOR] = candidate
                state[S_KIND] = DETECT_OFF if state[S_REMAINING] < OFF_REMAINING else DETECT_STUCK
    for a in range(3):
        state[S_RATE + a] = omega_b_rps[a]
    for r in range(6):
        state[S_CMD + r] = command[r]
    state[S_STARTED] = 1.0
    return int(state[S_ROTOR])


#: the shell's compiled copy of the core (the same function, numba's cache on disk)
_compiled_step = numba.njit(cache=True)(detector_step)


class RotorLossDetector:
    """The shell: ``step(omega_b_rps, command)`` once per exchange after the controller; the
    latched ``rotor`` (0-based, None while none), ``kind`` ("off"/"stuck") and ``residual_radps2``."""

    def __init__(self, af: Airframe, dt_s: float, **settings: float) -> None:
        self.arrays = detector_arrays(af, dt_s, **settings)
        self.state = new_detector_state(af.rotor_speed_min_radps)
        self._omega = np.empty(3)
        self._cmd = np.empty(6)

    def reset(self, rotor_speeds_radps: float | np.ndarray | None = None) -> None:
        """Forget everything; rotors modelled at ``rotor_speeds_radps`` (default idle)."""
        self.state = new_detector_state(float(self.arrays.limits[0]))
        if rotor_speeds_radps is not None:
            self.state[S_OMEGA_HAT:S_OMEGA_HAT + 6] = rotor_speeds_radps

    def step(self, omega_b_rps, command) -> int | None:
        self._omega[:] = omega_b_rps
        self._cmd[:] = command
        a = self.arrays
        r = _compiled_step(a.torque_per_w, a.inertia, a.signature, a.spin, a.limits, self.state, self._omega,
                           self._cmd)
        return None if r < 0 else r

    @property
    def rotor(self) -> int | None:
        r = int(self.state[S_ROTOR])
        return None if r < 0 else r

    @property
    def kind(self) -> str | None:
        k = int(self.state[S_KIND])
        return {DETECT_OFF: "off", DETECT_STUCK: "stuck"}.get(k)

    @property
    def residual_radps2(self) -> np.ndarray:
        return self.state[S_RES:S_RES + 3].copy()
