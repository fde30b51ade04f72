"""Full six-rotor rigid-body plant, eq. (1) of the paper (docs/controller.md §1.2, §10.1), for a
whole fleet at once.

Model (W z-up, B FLU; docs/controller.md §1.1), per vehicle:
  ṗ = v
  m v̇ = U1 R e3 − m g e3 − K (v − v_wind)             K = diag(drag_coeff_nspm), in W
  q̇ = ½ q ⊗ (0, ω)                                   attitude as a unit quaternion
  J ω̇ = −ω × (J ω) + M − G_a + D                      M = (U2, U3, U4)
  G_a = J_r Ω̄ (ωy, −ωx, 0),  Ω̄ = −Σ spin_r Ω_r         (= Σeven − Σodd, §1.2)
  D = diag(d) Θ̇,  Θ̇ = T(Θ) ω                         (d = damping_torque_coeff_nmsprad)
  τ Ω̇_r = Ω_cmd,r − Ω_r                              first-order motor lag (τ = 0: Ω = Ω_cmd)
  (U1, U2, U3, U4) = Mix · (Ω_r²)                      Mix from the rotor table (airframe.py)

Attitude is integrated as a quaternion (no gimbal lock in the state; renormalised after every
step, which is one cheap division); Euler angles and rates are derived only for the output
and for D. At |pitch| → π/2 the Euler rates of D are singular: cos θ is floored at 1e-6.

Actuators: per vehicle 6 normalised commands c ∈ [0, 1] (clipped) in airframe rotor order,
mapped linearly to a commanded speed ``Ω_cmd = Ω_min + c (Ω_max − Ω_min)`` [rad/s]. The
commands are held over the step (zero-order hold). Wind ``v_wind`` (N, 3) [m/s] in W, also
held over the step, enters only through the drag.

Ground contact (the plane z = 0), applied after each step:
  * a vehicle ``on_ground`` is integrated normally; if the step would leave it at z ≤ 0 (its
    vertical thrust component does not exceed its weight, plus drag) it is put back at rest:
    same x, y, z = 0, zero velocity and body rates, roll = pitch = 0, yaw kept. Otherwise it
    lifts off (``on_ground`` becomes False). Rotor speeds always evolve.
  * an airborne vehicle whose step ends below z = 0 touches down: z = 0, zero velocity and
    body rates, roll and pitch levelled, yaw kept (fully inelastic: no bounce, no tip-over,
    no sliding).
  * spawns at z = 0 start on the ground, levelled (their roll and pitch are ignored);
    spawns above start in the air at rest with the given attitude. Rotors start at Ω_min.

Rotor failures (``set_rotor_failure``; the failure types of PX4's MAV_CMD_INJECT_FAILURE):
  * OFF: the rotor's commanded speed is 0 and its floor Ω_min no longer applies, so it spins down
    by the motor lag τ (Ω = Ω0 e^(−t/τ); at once when τ = 0); its thrust b Ω² and reaction
    torque υ Ω² (and its share of Ω̄) follow the speed and vanish with it (< 1 % of the hover
    thrust after 2.3 τ, 0.07 s on hexa_2kg);
  * STUCK: the rotor holds the speed it had when the failure was set, whatever it is commanded.
  The failure is plain per-rotor arrays (the held speed replaces the command, the floor is fed
  to the step); with no failure set the step is the same arithmetic as without the feature.

Integration: classical RK4 at a fixed step, all vehicles in one numba-jitted call (a numpy
version costs ~300 µs per step in call overhead; the kernel a few µs).
"""
from __future__ import annotations

import math
from typing import Sequence

import numba
import numpy as np

from contracts.airframe import Airframe
from contracts.config_error import ConfigError
from contracts.fleet_state import ActuatorMode, FleetState
from contracts.rotation import euler_to_quat
from contracts.scenario import Spawn
from simulator.fleet_plant import checked_step_inputs

N_STATE = 19  # p(3) v(3) q(4) ω(3) Ω(6)
ROTOR_HEALTHY, ROTOR_OFF, ROTOR_STUCK = 0, 1, 2   # PX4's failure types: 1 OFF, 2 STUCK
_P, _V, _Q, _W, _R = 0, 3, 6, 10, 13


def dt_to_us(dt_s: float) -> int:
    """Fixed step [s] -> whole microseconds; the sim clock is an integer µs count."""
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0.0):
        raise ConfigError(f"dt_s: expected a positive step in seconds, got {dt_s!r}")
    dt_us = round(dt_s * 1e6)
    if dt_us < 1 or abs(dt_us - dt_s * 1e6) > 1e-6:
        raise ConfigError(f"dt_s: {dt_s} s is not a whole number of microseconds")
    return int(dt_us)


@numba.njit(cache=True)
def euler_and_rates(state, out):
    """Per vehicle: roll, pitch, yaw [rad] of q and their rates T(Θ)·ω [rad/s] into out (N, 6),
    with the operations of ``rotation.quat_to_euler`` and ``body_rates_to_euler_rates`` in
    their order (one compiled call per tick instead of ~30 small numpy operations)."""
    for i in range(state.shape[0]):
        w, x, y, z = state[i, _Q], state[i, _Q + 1], state[i, _Q + 2], state[i, _Q + 3]
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        sp = 2.0 * (w * y - z * x)
        pitch = math.asin(min(max(sp, -1.0), 1.0))
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        p, q, r = state[i, _W], state[i, _W + 1], state[i, _W + 2]
        cf, sf = math.cos(roll), math.sin(roll)
        ct, tt = math.cos(pitch), math.tan(pitch)
        out[i, 0] = roll
        out[i, 1] = pitch
        out[i, 2] = yaw
        out[i, 3] = 1.0 * p + sf * tt * q + cf * tt * r
        out[i, 4] = 0.0 * p + cf * q + -sf * r
        out[i, 5] = 0.0 * p + sf / ct * q + cf / ct * r


@numba.njit(cache=True)
def _deriv(x, om_cmd, wind, mix, spin, prm, out):
    """Right-hand side of eq. (1) for one vehicle. prm = [m, g, Jx, Jy, Jz, k1, k2, k3,
    dφ, dθ, dψ, J_r, τ]."""
    m, g = prm[0], prm[1]
    jx, jy, jz = prm[2], prm[3], prm[4]
    jr, tau = prm[11], prm[12]
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    u1 = 0.0
    u2 = 0.0
    u3 = 0.0
    u4 = 0.0
    obar = 0.0
    for r in range(6):
        om = x[13 + r]
        w = om * om
        u1 += mix[0, r] * w
        u2 += mix[1, r] * w
        u3 += mix[2, r] * w
        u4 += mix[3, r] * w
        obar -= spin[r] * om
        out[13 + r] = (om_cmd[r] - om) / tau if tau > 0.0 else 0.0
    # R e3 (third column of the body->world matrix)
    r13 = 2.0 * (qx * qz + qw * qy)
    r23 = 2.0 * (qy * qz - qw * qx)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
    out[0] = x[3]
    out[1] = x[4]
    out[2] = x[5]
    out[3] = (u1 * r13 - prm[5] * (x[3] - wind[0])) / m
    out[4] = (u1 * r23 - prm[6] * (x[4] - wind[1])) / m
    out[5] = (u1 * r33 - prm[7] * (x[5] - wind[2])) / m - g
    out[6] = -0.5 * (qx * wx + qy * wy + qz * wz)
    out[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    out[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    # Euler rates for D = diag(d)·T(Θ)ω (docs/controller.md §1.1, §1.2)
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    sp = 2.0 * (qw * qy - qz * qx)
    sp = min(1.0, max(-1.0, sp))
    pitch = math.asin(sp)
    cf, sf = math.cos(roll), math.sin(roll)
    ct = max(math.cos(pitch), 1e-6)
    tt = math.sin(pitch) / ct
    droll = wx + sf * tt * wy + cf * tt * wz
    dpitch = cf * wy - sf * wz
    dyaw = (sf * wy + cf * wz) / ct
    # J ω̇ = −ω × (J ω) + M − G_a + D,  G_a = J_r Ω̄ (ωy, −ωx, 0)
    out[10] = (-(wy * jz * wz - wz * jy * wy) + u2 - jr * obar * wy + prm[8] * droll) / jx
    out[11] = (-(wz * jx * wx - wx * jz * wz) + u3 + jr * obar * wx + prm[9] * dpitch) / jy
    out[12] = (-(wx * jy * wy - wy * jx * wx) + u4 + prm[10] * dyaw) / jz


@numba.njit(cache=True)
def _rest_level(x):
    """Put a vehicle at rest on z = 0: zero v and ω, roll = pitch = 0, yaw kept."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    x[2] = 0.0
    for k in range(3, 6):
        x[k] = 0.0
    x[6] = math.cos(0.5 * yaw)
    x[7] = 0.0
    x[8] = 0.0
    x[9] = math.sin(0.5 * yaw)
    for k in range(10, 13):
        x[k] = 0.0


@numba.njit(cache=True)
def rk4_fleet_step(state, om_cmd, wind, on_ground, mix, spin, prm, om_lim, om_floor, dt):
    """Advance every vehicle by one RK4 step of length dt [s], in place.

    state (N, 19), om_cmd (N, 6) [rad/s], wind (N, 3) [m/s], on_ground (N,) bool,
    mix (4, 6), spin (6,), prm (13,), om_lim = (Ω_min, Ω_max), om_floor (N, 6) the lowest
    speed of each rotor (Ω_min, 0 for a rotor that is OFF) [rad/s]. Ground rule: module docstring.
    """
    n = state.shape[0]
    k1 = np.empty(19)
    k2 = np.empty(19)
    k3 = np.empty(19)
    k4 = np.empty(19)
    tmp = np.empty(19)
    for i in range(n):
        x = state[i]
        if prm[12] <= 0.0:
            for r in range(6):
                x[13 + r] = om_cmd[i, r]
        x0, y0 = x[0], x[1]
        q0w, q0x, q0y, q0z = x[6], x[7], x[8], x[9]
        _deriv(x, om_cmd[i], wind[i], mix, spin, prm, k1)
        for k in range(19):
            tmp[k] = x[k] + 0.5 * dt * k1[k]
        _deriv(tmp, om_cmd[i], wind[i], mix, spin, prm, k2)
        for k in range(19):
            tmp[k] = x[k] + 0.5 * dt * k2[k]
        _deriv(tmp, om_cmd[i], wind[i], mix, spin, prm, k3)
        for k in range(19):
            tmp[k] = x[k] + dt * k3[k]
        _deriv(tmp, om_cmd[i], wind[i], mix, spin, prm, k4)
        for k in range(19):
            x[k] += dt / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
        qn = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
        for k in range(6, 10):
            x[k] /= qn
        for r in range(6):
            x[13 + r] = min(om_lim[1], max(om_floor[i, r], x[13 + r]))
        if on_ground[i]:
            if x[2] <= 0.0:  # held by the ground: the pose before the step is kept
                x[0] = x0
                x[1] = y0
                x[6], x[7], x[8], x[9] = q0w, q0x, q0y, q0z
                _rest_level(x)
            else:
                on_ground[i] = False
        elif x[2] < 0.0:
            _rest_level(x)
            on_ground[i] = True


class RigidFleetPlant:
    """N six-rotor rigid bodies (eq. 1) integrated together; FleetPlant, actuator_mode "rotor".

    airframe: a 6-rotor ``Airframe``; spawns: one ``Spawn`` per vehicle (z ≥ 0);
    dt_s: fixed step [s], a whole number of microseconds.
    """

    actuator_mode: ActuatorMode = "rotor"

    def __init__(self, airframe: Airframe, spawns: Sequence[Spawn], dt_s: float) -> None:
        if airframe.n_rotors != 6:
            raise ConfigError(f"airframe '{airframe.name}': rotors: the rigid plant needs 6 rotors, "
                              f"got {airframe.n_rotors}")
        if not spawns:
            raise ConfigError("vehicles: the fleet needs at least one spawn")
        self.airframe = airframe
        self.n_vehicles = len(spawns)
        self.dt_s = float(dt_s)
        self._dt_us = dt_to_us(dt_s)
        self._k = 0
        a = airframe
        self._mix = np.ascontiguousarray(a.mixing_matrix())
        self._spin = a.spins()
        self._prm = np.array([a.mass_kg, a.gravity_mps2, *a.inertia_kgm2, *a.drag_coeff_nspm,
                              *a.damping_torque_coeff_nmsprad, a.rotor_inertia_kgm2,
                              a.motor_time_constant_s])
        self._om_lim = np.array([a.rotor_speed_min_radps, a.rotor_speed_max_radps])
        self._state = np.zeros((self.n_vehicles, N_STATE))
        self._on_ground = np.zeros(self.n_vehicles, dtype=np.bool_)
        for i, s in enumerate(spawns):
            if s.position_m[2] < 0.0:
                raise ConfigError(f"vehicles[{i}].position_m: z = {s.position_m[2]} m is below the ground (z up)")
            ground = s.position_m[2] == 0.0
            euler = (0.0, 0.0, s.euler_rad[2]) if ground else s.euler_rad
            self._state[i, _P:_P + 3] = s.position_m
            self._state[i, _Q:_Q + 4] = euler_to_quat(np.array(euler, float))
            self._state[i, _R:_R + 6] = a.rotor_speed_min_radps
            self._on_ground[i] = ground
        self._zero_wind = np.zeros((self.n_vehicles, 3))
        # rotor failures: kind per rotor (ROTOR_HEALTHY/OFF/STUCK), the speed a failed rotor is
        # held at [rad/s] (0 when OFF) and each rotor's speed floor [rad/s]
        self._rotor_failure = np.zeros((self.n_vehicles, 6), dtype=np.int8)
        self._failed_speed_radps = np.zeros((self.n_vehicles, 6))
        self._om_floor = np.full((self.n_vehicles, 6), a.rotor_speed_min_radps)

    @property
    def time_us(self) -> int:
        """Sim time [µs] = steps taken × dt."""
        return self._k * self._dt_us

    def command_to_speed_radps(self, command: np.ndarray) -> np.ndarray:
        """Normalised commands (clipped to [0, 1]) -> commanded rotor speeds [rad/s]."""
        lo, hi = self._om_lim
        return lo + np.clip(command, 0.0, 1.0) * (hi - lo)

    def step(self, actuators: np.ndarray, wind_w_mps: np.ndarray | None = None,
             armed: np.ndarray | None = None) -> None:
        """Advance the fleet by dt with the rotor commands (N, 6) ∈ [0, 1] and the wind
        (N, 3) [m/s] in W (None = calm) held over the step. ``armed`` is accepted for the
        protocol: a disarmed vehicle's commands are zero (rotors at their minimum speed)."""
        cmd, wind = checked_step_inputs(self.n_vehicles, actuators, wind_w_mps, self._zero_wind, "rotor command")
        if armed is not None and not np.asarray(armed).all():
            cmd = np.where(np.asarray(armed, dtype=bool)[:, None], cmd, 0.0)
        om_cmd = self.command_to_speed_radps(cmd)
        if self._rotor_failure.any():
            om_cmd = np.where(self._rotor_failure != ROTOR_HEALTHY, self._failed_speed_radps, om_cmd)
        rk4_fleet_step(self._state, om_cmd, wind, self._on_ground,
                       self._mix, self._spin, self._prm, self._om_lim, self._om_floor, self.dt_s)
        self._k += 1

    def set_rotor_failure(self, vehicle: int, rotor: int, kind: str) -> None:
        """Fail rotor ``rotor`` (0-based, airframe rotor order) of vehicle ``vehicle`` (0-based):
        ``kind`` "off" (spins down, no thrust) or "stuck" (holds its present speed); see the
        module docstring. A rotor that has failed fails anew (a stuck rotor can then be cut)."""
        self._check_rotor(vehicle, rotor)
        if kind == "off":
            self._rotor_failure[vehicle, rotor] = ROTOR_OFF
            self._failed_speed_radps[vehicle, rotor] = 0.0
            self._om_floor[vehicle, rotor] = 0.0
        elif kind == "stuck":
            self._rotor_failure[vehicle, rotor] = ROTOR_STUCK
            self._failed_speed_radps[vehicle, rotor] = self._state[vehicle, _R + rotor]
            self._om_floor[vehicle, rotor] = self._om_lim[0]
        else:
            raise ValueError(f"rotor failure: kind must be 'off' or 'stuck', got {kind!r}")

    def clear_rotor_failure(self, vehicle: int, rotor: int) -> None:
        """Rotor ``rotor`` of vehicle ``vehicle`` follows its commands again (from its present
        speed, raised to Ω_min if it had spun down below)."""
        self._check_rotor(vehicle, rotor)
        self._rotor_failure[vehicle, rotor] = ROTOR_HEALTHY
        self._failed_speed_radps[vehicle, rotor] = 0.0
        self._om_floor[vehicle, rotor] = self._om_lim[0]
        x = self._state[vehicle]
        x[_R + rotor] = max(x[_R + rotor], self._om_lim[0])

    def rotor_failures(self) -> np.ndarray:
        """(N, 6) int8: ROTOR_HEALTHY (0), ROTOR_OFF (1) or ROTOR_STUCK (2) per rotor (a copy)."""
        return self._rotor_failure.copy()

    def _check_rotor(self, vehicle: int, rotor: int) -> None:
        if not 0 <= vehicle < self.n_vehicles:
            raise ValueError(f"rotor failure: vehicle {vehicle} is not in 0..{self.n_vehicles - 1}")
        if not 0 <= rotor < 6:
            raise ValueError(f"rotor failure: rotor {rotor} is not in 0..5")

    # the live arrays and constants the per-step and per-exchange kernels work on
    # (simulator/fleet_exchange.py steps them in place)

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """(mix, spin, prm, om_lim, om_floor) of ``rk4_fleet_step``."""
        return self._mix, self._spin, self._prm, self._om_lim, self._om_floor

    @property
    def failure_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(rotor failure kind (N, 6) int8, held speed of a failed rotor (N, 6) [rad/s]): a
        failed rotor's speed command is the held speed (``step``)."""
        return self._rotor_failure, self._failed_speed_radps

    @property
    def state_array(self) -> np.ndarray:
        """(N, 19) the live state (p, v, q, ω, Ω), stepped in place."""
        return self._state

    @property
    def on_ground_array(self) -> np.ndarray:
        """(N,) bool, the live ground flags."""
        return self._on_ground

    @property
    def steps_taken(self) -> int:
        return self._k

    @steps_taken.setter
    def steps_taken(self, k: int) -> None:
        self._k = k

    @property
    def dt_us(self) -> int:
        return self._dt_us

    def set_state(self, index: int, *, pos_w_m=None, vel_w_mps=None, euler_rad=None,
                  omega_b_rps=None, rotor_speeds_radps=None, on_ground: bool | None = None) -> None:
        """Overwrite parts of vehicle ``index``'s state (test set-ups, scenario initial rates).
        Units as in FleetState; rotor speeds are clipped to the airframe's limits (from 0 for a
        rotor that is OFF)."""
        x = self._state[index]
        if pos_w_m is not None:
            x[_P:_P + 3] = pos_w_m
        if vel_w_mps is not None:
            x[_V:_V + 3] = vel_w_mps
        if euler_rad is not None:
            x[_Q:_Q + 4] = euler_to_quat(np.asarray(euler_rad, float))
        if omega_b_rps is not None:
            x[_W:_W + 3] = omega_b_rps
        if rotor_speeds_radps is not None:
            x[_R:_R + 6] = np.clip(rotor_speeds_radps, self._om_floor[index], self._om_lim[1])
        if on_ground is not None:
            self._on_ground[index] = on_ground

    def rotor_speeds_radps(self) -> np.ndarray:
        """(N, 6) current rotor speeds [rad/s] (a copy)."""
        return self._state[:, _R:_R + 6].copy()

    def rotor_speeds_view_radps(self) -> np.ndarray:
        """(N, 6) rotor speeds [rad/s] as a read-only view of the live state: it follows every
        step (for the battery, which reads them once per physics step without a copy)."""
        view = self._state[:, _R:_R + 6]
        view.flags.writeable = False
        return view

    def true_state(self) -> FleetState:
        """Exact state at ``time_us`` (copies; Euler angles and rates derived from q, ω)."""
        return self.state_of(self._state, self._on_ground, self.time_us)

    def state_of(self, x: np.ndarray, on_ground: np.ndarray, time_us: int) -> FleetState:
        """The FleetState of a (N, 19) state array and its ground flags at ``time_us`` (copies)."""
        er = np.empty((self.n_vehicles, 6))
        euler_and_rates(x, er)
        return FleetState(time_us=time_us, pos_w_m=x[:, _P:_P + 3].copy(),
                          vel_w_mps=x[:, _V:_V + 3].copy(), euler_rad=er[:, 0:3], quat_wb=x[:, _Q:_Q + 4].copy(),
                          omega_b_rps=x[:, _W:_W + 3].copy(), euler_rate_rps=er[:, 3:6],
                          on_ground=on_ground.copy())
