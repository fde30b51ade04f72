"""Seeded disturbance models: wind gusts on the plant, white noise on the measured state.

Randomness comes only from the ``numpy.random.Generator`` passed in. With every
standard deviation at zero nothing is drawn and the exact values are returned.
"""
from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from contracts.config_error import ConfigError
from contracts.fleet_state import FleetState
from simulator.quat_kernel import euler_to_quat_into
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
        self._slots = np.array([self._drawn.index(k) if k in self._drawn else -1 for k in range(4)], dtype=np.int64)
        self._stds_arr = np.array(stds, dtype=float)

    def apply(self, state: FleetState) -> FleetState:
        """Return a noisy copy of ``state`` (the input is not modified)."""
        if not self.config.enabled:
            return state
        n = state.pos_w_m.shape[0]
        draws = self._rng.standard_normal((len(self._drawn), n, 3))
        out = np.empty((5, n, 3))
        quat = np.empty((n, 4))
        noisy_state_into(state.pos_w_m, state.vel_w_mps, state.euler_rad, state.omega_b_rps, state.euler_rate_rps,
                         state.quat_wb, draws, self._slots, self._stds_arr, out, quat)
        return FleetState(state.time_us, out[0], out[1], out[2], quat, out[3], out[4], state.on_ground)


@numba.njit(cache=True)
def noisy_state_into(pos, vel, euler, omega, erate, quat, draws, slots, stds, out, quat_out):
    """``MeasurementNoise.apply`` in one compiled call: out[0..4] = pos, vel, euler, omega,
    erate (N, 3) plus their noise (quantity k = position, velocity, angles, rates takes draw
    slots[k] scaled by stds[k], none if slots[k] < 0; the rates' draw goes on omega and erate),
    quat_out the quaternion of the noisy angles (the input's without angle noise). The
    operations of the per-quantity numpy expressions: x + std * n."""
    for i in range(pos.shape[0]):
        for c in range(3):
            out[0, i, c] = pos[i, c] + stds[0] * draws[slots[0], i, c] if slots[0] >= 0 else pos[i, c]
            out[1, i, c] = vel[i, c] + stds[1] * draws[slots[1], i, c] if slots[1] >= 0 else vel[i, c]
            out[2, i, c] = euler[i, c] + stds[2] * draws[slots[2], i, c] if slots[2] >= 0 else euler[i, c]
            if slots[3] >= 0:
                w = stds[3] * draws[slots[3], i, c]
                out[3, i, c] = omega[i, c] + w
                out[4, i, c] = erate[i, c] + w
            else:
                out[3, i, c] = omega[i, c]
                out[4, i, c] = erate[i, c]
    if slots[2] >= 0:
        euler_to_quat_into(out[2], quat_out)
    else:
        quat_out[:] = quat
