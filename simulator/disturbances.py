"""Seeded disturbance models: wind gusts on the plant, white noise on the measured state.

Randomness comes only from the ``numpy.random.Generator`` passed in. With every
standard deviation at zero nothing is drawn and the exact values are returned.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from contracts.config_error import ConfigError
from contracts.fleet_state import FleetState
from simulator.quat_kernel import euler_to_quat_fleet
from contracts.scenario import NoiseConfig, WindConfig


class WindGust:
    """Wind in W [m/s] per vehicle: a constant mean plus first-order Gauss–Markov gusts,
    independent per vehicle and axis.

    Gust g (stationary std σ, correlation time τ) uses the exact discretisation of
    dg = −g/τ dt + σ sqrt(2/τ) dW:  g ← a g + σ sqrt(1 − a²) n,  a = exp(−dt/τ), n ~ N(0, 1).
    The initial gust is drawn from the stationary distribution N(0, σ²), so the process is
    stationary from t = 0. ``sample()`` advances one step and returns mean + g, shape (N, 3).
    """

    def __init__(self, config: WindConfig, n_vehicles: int, dt_s: float, rng: np.random.Generator) -> None:
        if n_vehicles < 1:
            raise ConfigError(f"vehicles: need at least one vehicle, got {n_vehicles}")
        if not dt_s > 0.0:
            raise ConfigError(f"dt_s: must be > 0, got {dt_s}")
        if config.gust_std_mps < 0.0 or not config.gust_time_constant_s > 0.0:
            raise ConfigError("wind: gust_std_mps must be >= 0 and gust_time_constant_s > 0")
        self.config = config
        self._rng = rng
        self._mean = np.broadcast_to(np.asarray(config.mean_w_mps, float), (n_vehicles, 3)).copy()
        self._std = float(config.gust_std_mps)
        self._a = math.exp(-dt_s / config.gust_time_constant_s)
        self._b = self._std * math.sqrt(1.0 - self._a * self._a)
        if self._std > 0.0:
            self._gust = self._std * rng.standard_normal((n_vehicles, 3))
        else:
            self._gust = np.zeros((n_vehicles, 3))

    @property
    def gust_w_mps(self) -> np.ndarray:
        """Current gust component (N, 3) [m/s] (a copy)."""
        return self._gust.copy()

    def sample(self) -> np.ndarray:
        """Advance the gusts by one step; return the wind (N, 3) [m/s] in W."""
        if self._std > 0.0:
            self._gust = self._a * self._gust + self._b * self._rng.standard_normal(self._gust.shape)
        return self._mean + self._gust

    # what a compiled loop of ``sample`` needs (simulator/fleet_exchange.py): g <- decay g + drive n,
    # wind = mean + g, with the normals of ``draw_step_normals``; ``gust_state`` is advanced in place

    def draw_step_normals(self, n_steps: int) -> np.ndarray:
        """(n_steps, N, 3) the normals ``n_steps`` calls of ``sample`` would draw, in one draw
        (the same numbers: a Generator fills an array in draw order); (0, N, 3) without gusts."""
        if self._std > 0.0:
            return self._rng.standard_normal((n_steps,) + self._gust.shape)
        return np.empty((0,) + self._gust.shape)

    @property
    def mean_w_mps(self) -> np.ndarray:
        return self._mean

    @property
    def gust_state(self) -> np.ndarray:
        """(N, 3) the live gust array [m/s]."""
        return self._gust

    @property
    def decay(self) -> float:
        return self._a

    @property
    def drive(self) -> float:
        return self._b


class MeasurementNoise:
    """White Gaussian measurement noise on the state sent to the autopilot.

    position += N(0, position_std_m²), velocity += N(0, velocity_std_mps²), Euler angles +=
    N(0, angle_std_rad²) (the quaternion is rebuilt from the noisy angles, so the two agree),
    body rates += n_ω with n_ω ~ N(0, rate_std_rps²); the same gyro draw n_ω is added to the
    Euler rates (exact for the paper plant, where ẋ_{q1} − x_{q2} = f_{q1} is noise-free, and
    first-order in the angles for the rigid plant, where Θ̇ = T(Θ)ω and T = I + O(Θ)).
    Draw order per call: position, velocity, angles, rates (each (N, 3), skipped if std = 0),
    taken in one call of the generator (the same numbers as one call per quantity).
    ``on_ground`` and the time stamp are passed through.
    """

    def __init__(self, config: NoiseConfig, rng: np.random.Generator) -> None:
        for k, v in dataclasses.asdict(config).items():
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"noise.{k}: must be >= 0, got {v}")
        self.config = config
        self._rng = rng
        stds = (config.position_std_m, config.velocity_std_mps, config.angle_std_rad, config.rate_std_rps)
        self._drawn = tuple(k for k, s in enumerate(stds) if s > 0.0)  # which quantities draw, in order
        self._stds = stds

    def apply(self, state: FleetState) -> FleetState:
        """Return a noisy copy of ``state`` (the input is not modified)."""
        c = self.config
        if not c.enabled:
            return state
        draws = self._rng.standard_normal((len(self._drawn),) + state.pos_w_m.shape)
        n: list[np.ndarray | None] = [None] * 4
        for j, k in enumerate(self._drawn):
            n[k] = self._stds[k] * draws[j]
        n_p, n_v, n_a, n_w = n
        pos = state.pos_w_m if n_p is None else state.pos_w_m + n_p
        vel = state.vel_w_mps if n_v is None else state.vel_w_mps + n_v
        if n_a is None:
            euler, quat = state.euler_rad, state.quat_wb
        else:
            euler = state.euler_rad + n_a
            quat = euler_to_quat_fleet(euler)
        omega = state.omega_b_rps if n_w is None else state.omega_b_rps + n_w
        erate = state.euler_rate_rps if n_w is None else state.euler_rate_rps + n_w
        return dataclasses.replace(state, pos_w_m=pos, vel_w_mps=vel, euler_rad=euler, quat_wb=quat,
                                   omega_b_rps=omega, euler_rate_rps=erate)
