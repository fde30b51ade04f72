"""The paper's decoupled channel plant (docs/controller.md §1.3) for a fleet.

Per vehicle, attitude channels q = roll, pitch, yaw (eq. 6):
  ẋ_{q1} = x_{q2} + f_{q1},        f_{q1} = 0.1 sin(x_{q1}) sin(x_{q2})   (if paper_disturbances)
  ẋ_{q2} = sat_{uN}(u_q) + f_{q2} + d_q,   f_{q2} = 0                       (docs/controller.md §13.2 choice)
  d_1 = dφ φ̇/Jx + θ̇ψ̇ (Jy − Jz)/Jx − J_r θ̇ Ω̄/Jx                           (docs/controller.md §15 item 2, with /J)
  d_2 = dθ θ̇/Jy + φ̇ψ̇ (Jz − Jx)/Jy + J_r φ̇ Ω̄/Jy                           (sign of eq. 1, §15 item 1)
  d_3 = dψ ψ̇/Jz + φ̇θ̇ (Jx − Jy)/Jz
with the Euler rates (φ̇, θ̇, ψ̇) = ẋ_{q1}. Ω̄ = −Σ spin_r Ω_r comes from the mixer: the wrench
U = (U1, Jx u_φ, Jy u_θ, Jz u_ψ) (saturated u), U1 = sqrt(u1² + u2² + (u3 + m g)²) (eq. 25),
inverted with the minimum-norm inverse of §10.2, squared speeds clipped at 0 (no upper limit:
the paper has none). Ω̄ is constant over a step (zero-order hold of the inputs).

Position axes n = x, y, z (eq. 24):
  η̇_{n1} = η_{n2} + g_{n1},        g_{n1} = 0.1 sin(η_{n1} η_{n2})        (if paper_disturbances)
  η̇_{n2} = u_n/m + g_{n2} + d_n,   g_{n2} = (η_{n1} + η_{n2}) cos(η_{n1}) (if paper_disturbances)
  d_n = −k_n (η_{n2} − v_wind,n)/m                                         (docs/controller.md §15 item 3)
Following docs/controller.md §15 item 9, ``z_disturbance_scale`` multiplies g_{3,2} only (x, y stay
literal; g_{3,1} is unscaled). ``paper_disturbances = False`` removes g and f; the physical
d_q and d_n stay.

Inputs per vehicle (actuator_mode "channel"): (u1, u2, u3) [N] position-channel forces in W,
then (u_φ, u_θ, u_ψ) [rad/s²], saturated at the airframe's u_N inside the plant (eq. 6).
There is no ground contact (the paper has none): z may go negative; on_ground is always False.

FleetState mapping: pos = η1, vel = η2, euler = x_{q1}, omega_b = x_{q2} (the paper identifies
x_{q2} with the body rate), euler_rate = ẋ_{q1}, quat from euler.
Integration: classical RK4, fixed step, zero-order hold, all vehicles in one numba call.
"""
from __future__ import annotations

import math
from typing import Sequence

import numba
import numpy as np

from contracts.airframe import Airframe
from contracts.config_error import ConfigError
from contracts.fleet_state import ActuatorMode, FleetState
from contracts.scenario import Spawn
from simulator.fleet_plant import checked_step_inputs
from simulator.rigid_plant import dt_to_us

N_STATE = 12  # η1(3) η2(3) x1(3) x2(3)


@numba.njit(cache=True)
def _deriv(x, u, obar, wind, prm, out):
    """RHS for one vehicle; u = (u1, u2, u3, sat u_φ, sat u_θ, sat u_ψ).
    prm = [m, g, Jx, Jy, Jz, k1, k2, k3, dφ, dθ, dψ, J_r, u_N, disturbances(0/1), z_scale]."""
    m = prm[0]
    jx, jy, jz = prm[2], prm[3], prm[4]
    jr, dist, zs = prm[11], prm[13], prm[14]
    for n in range(3):
        e1 = x[n]
        e2 = x[3 + n]
        g1 = dist * 0.1 * math.sin(e1 * e2)
        g2 = dist * (e1 + e2) * math.cos(e1)
        if n == 2:
            g2 *= zs
        out[n] = e2 + g1
        out[3 + n] = u[n] / m + g2 - prm[5 + n] * (e2 - wind[n]) / m
    for q in range(3):
        out[6 + q] = x[9 + q] + dist * 0.1 * math.sin(x[6 + q]) * math.sin(x[9 + q])
    rp, rt, ry = out[6], out[7], out[8]  # Euler rates = ẋ_{q1}
    out[9] = u[3] + prm[8] * rp / jx + rt * ry * (jy - jz) / jx - jr * rt * obar / jx
    out[10] = u[4] + prm[9] * rt / jy + rp * ry * (jz - jx) / jy + jr * rp * obar / jy
    out[11] = u[5] + prm[10] * ry / jz + rp * rt * (jx - jy) / jz


@numba.njit(cache=True)
def _gyro_speed_sum(u, pinv, spin, prm):
    """Ω̄ = −Σ spin_r Ω_r from the min-norm mixer inverse (docs/controller.md §10.2), Ω_r² clipped at 0."""
    m, g = prm[0], prm[1]
    u1 = math.sqrt(u[0] * u[0] + u[1] * u[1] + (u[2] + m * g) ** 2)
    wr = (u1, prm[2] * u[3], prm[3] * u[4], prm[4] * u[5])
    obar = 0.0
    for r in range(pinv.shape[0]):
        w = 0.0
        for k in range(4):
            w += pinv[r, k] * wr[k]
        obar -= spin[r] * math.sqrt(max(w, 0.0))
    return obar


@numba.njit(cache=True)
def rk4_paper_step(state, inputs, wind, pinv, spin, prm, dt):
    """Advance every vehicle by one RK4 step [s], in place. state (N, 12), inputs (N, 6),
    wind (N, 3) [m/s]."""
    n = state.shape[0]
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    k4 = np.empty(12)
    tmp = np.empty(12)
    u = np.empty(6)
    un = prm[12]
    for i in range(n):
        x = state[i]
        for j in range(3):
            u[j] = inputs[i, j]
            u[3 + j] = min(un, max(-un, inputs[i, 3 + j]))  # sat_{uN}, eq. (6)
        obar = _gyro_speed_sum(u, pinv, spin, prm)
        _deriv(x, u, obar, wind[i], prm, k1)
        for k in range(12):
            tmp[k] = x[k] + 0.5 * dt * k1[k]
        _deriv(tmp, u, obar, wind[i], prm, k2)
        for k in range(12):
            tmp[k] = x[k] + 0.5 * dt * k2[k]
        _deriv(tmp, u, obar, wind[i], prm, k3)
        for k in range(12):
            tmp[k] = x[k] + dt * k3[k]
        _deriv(tmp, u, obar, wind[i], prm, k4)
        for k in range(12):
            x[k] += dt / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])


@numba.njit(cache=True)
def _derived(state, disturbances):
    """Per vehicle: unit quaternion (w, x, y, z; w >= 0) of the Euler angles, and the Euler
    rates x_{q2} + f_{q1}; the scalar form of ``rotation.euler_to_quat`` (tested against it)."""
    n = state.shape[0]
    out = np.empty((n, 7))
    for i in range(n):
        cf, sf = math.cos(0.5 * state[i, 6]), math.sin(0.5 * state[i, 6])
        ct, st = math.cos(0.5 * state[i, 7]), math.sin(0.5 * state[i, 7])
        cp, sp = math.cos(0.5 * state[i, 8]), math.sin(0.5 * state[i, 8])
        w = cp * ct * cf + sp * st * sf
        x = cp * ct * sf - sp * st * cf
        y = cp * st * cf + sp * ct * sf
        z = sp * ct * cf - cp * st * sf
        sg = -1.0 if w < 0.0 else 1.0
        out[i, 0] = sg * w
        out[i, 1] = sg * x
        out[i, 2] = sg * y
        out[i, 3] = sg * z
        for q in range(3):
            x1 = state[i, 6 + q]
            x2 = state[i, 9 + q]
            out[i, 4 + q] = x2 + (0.1 * math.sin(x1) * math.sin(x2) if disturbances else 0.0)
    return out


class PaperFleetPlant:
    """The paper's decoupled plant for N vehicles; FleetPlant, actuator_mode "channel".

    airframe: supplies m, J, K, d, J_r, the rotor table (for Ω̄) and u_N;
    spawns: initial η1 = position, x_{q1} = Euler angles, all rates zero; dt_s: step [s];
    paper_disturbances: include g_{n1}, g_{n2}, f_{q1} of §1.3 (the paper's Section 4);
    z_disturbance_scale: factor on g_{3,2} (docs/controller.md §15 item 9, default 0.1).
    """

    actuator_mode: ActuatorMode = "channel"

    def __init__(self, airframe: Airframe, spawns: Sequence[Spawn], dt_s: float,
                 paper_disturbances: bool = True, z_disturbance_scale: float = 0.1) -> None:
        if not spawns:
            raise ConfigError("vehicles: the fleet needs at least one spawn")
        if not (math.isfinite(z_disturbance_scale) and z_disturbance_scale >= 0.0):
            raise ConfigError(f"plant.z_disturbance_scale: must be >= 0, got {z_disturbance_scale}")
        self.airframe = airframe
        self.n_vehicles = len(spawns)
        self.dt_s = float(dt_s)
        self._dt_us = dt_to_us(dt_s)
        self._k = 0
        self.paper_disturbances = bool(paper_disturbances)
        self.z_disturbance_scale = float(z_disturbance_scale)
        a = airframe
        self._pinv = np.ascontiguousarray(a.mixing_pinv())
        self._spin = a.spins()
        self._prm = np.array([a.mass_kg, a.gravity_mps2, *a.inertia_kgm2, *a.drag_coeff_nspm,
                              *a.damping_torque_coeff_nmsprad, a.rotor_inertia_kgm2,
                              a.channel_input_limit_radps2, 1.0 if paper_disturbances else 0.0,
                              self.z_disturbance_scale])
        self._state = np.zeros((self.n_vehicles, N_STATE))
        for i, s in enumerate(spawns):
            self._state[i, 0:3] = s.position_m
            self._state[i, 6:9] = s.euler_rad
        self._zero_wind = np.zeros((self.n_vehicles, 3))

    @property
    def time_us(self) -> int:
        """Sim time [µs] = steps taken × dt."""
        return self._k * self._dt_us

    def step(self, actuators: np.ndarray, wind_w_mps: np.ndarray | None = None,
             armed: np.ndarray | None = None) -> None:
        """Advance by dt with channel inputs (N, 6) = (u1, u2, u3 [N], u_φ, u_θ, u_ψ [rad/s²])
        and wind (N, 3) [m/s] in W (None = calm), both held over the step.

        ``armed`` (N,) bool, None = all: a disarmed vehicle holds its state (the paper's model
        has no ground to rest on, so "at rest" means not integrated); time still advances."""
        u, wind = checked_step_inputs(self.n_vehicles, actuators, wind_w_mps, self._zero_wind, "channel input")
        held = None
        if armed is not None and not np.asarray(armed).all():
            idle = ~np.asarray(armed, dtype=bool)
            held = (idle, self._state[idle].copy())
        rk4_paper_step(self._state, u, wind, self._pinv, self._spin, self._prm, self.dt_s)
        if held is not None:
            self._state[held[0]] = held[1]
        self._k += 1

    def set_state(self, index: int, *, pos_w_m=None, vel_w_mps=None, euler_rad=None,
                  omega_b_rps=None) -> None:
        """Overwrite parts of vehicle ``index``'s state: η1, η2, x_{q1}, x_{q2} (FleetState units)."""
        x = self._state[index]
        for sl, v in ((slice(0, 3), pos_w_m), (slice(3, 6), vel_w_mps), (slice(6, 9), euler_rad),
                      (slice(9, 12), omega_b_rps)):
            if v is not None:
                x[sl] = v

    def true_state(self) -> FleetState:
        """Exact state at ``time_us`` (copies); euler_rate = ẋ_{q1} = x_{q2} + f_{q1}."""
        s = self._state
        d = _derived(s, self.paper_disturbances)
        return FleetState(time_us=self.time_us, pos_w_m=s[:, 0:3].copy(), vel_w_mps=s[:, 3:6].copy(),
                          euler_rad=s[:, 6:9].copy(), quat_wb=d[:, 0:4], omega_b_rps=s[:, 9:12].copy(),
                          euler_rate_rps=d[:, 4:7], on_ground=np.zeros(self.n_vehicles, dtype=bool))
