"""Mission data: the helix reference and the time-varying constraint envelope (pure data + math).

Frames: world W, z up (docs/controller.md §1.1). Mission time ``t`` [s] is measured from the
start of the helix item; every expression below is a function of that time only.

The helix of the paper (docs/controller.md §14.1) is
    x_d = cx + r sin(w t + phase),  y_d = cy + r cos(w t + phase),  z_d = cz + v_z t,
    yaw_d = A_yaw sin(w_yaw t)
and each vehicle flies it about its own offset ``delta_i`` (docs/controller.md §12.1).

An envelope bound is a sum of terms of ``t``:  c0 + c1 t + sum_k A_k sin(w_k t + p_k).
This covers the paper's forms (§14.1): x in (0.4 sin t - 0.5, 0.6 + 0.1 cos t), z in
(0.5 t - 0.8, 0.5 t + 0.8). Bounds are absolute positions in W relative to the vehicle's
offset, so an offset shifts the reference and its envelope together.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

AXES = ("x", "y", "z")


def mission_time_s(time_us: int, start_us: int = 0) -> float:
    """Mission time [s] from sim time stamps [us]; the one conversion every runner uses, so
    that the in-process runner and the SITL processes compute bit-identical references."""
    return (time_us - start_us) / 1e6


@dataclass(frozen=True)
class SineTerm:
    """amplitude_m * sin(angular_rate_rps * t + phase_rad)."""

    amplitude_m: float
    angular_rate_rps: float
    phase_rad: float = 0.0


@dataclass(frozen=True)
class Bound:
    """c0 + c1 t + sum of sines [m]; t is mission time [s]."""

    constant_m: float
    rate_mps: float = 0.0
    sines: tuple[SineTerm, ...] = ()

    def value(self, t_s: float) -> float:
        v = self.constant_m + self.rate_mps * t_s
        for s in self.sines:
            v += s.amplitude_m * math.sin(s.angular_rate_rps * t_s + s.phase_rad)
        return v

    def rate(self, t_s: float) -> float:
        """d/dt of the bound [m/s]."""
        d = self.rate_mps
        for s in self.sines:
            d += s.amplitude_m * s.angular_rate_rps * math.cos(s.angular_rate_rps * t_s + s.phase_rad)
        return d


@dataclass(frozen=True)
class AxisEnvelope:
    """k_c(t) < y(t) < kbar_c(t) on one axis (eq. 27)."""

    lower: Bound
    upper: Bound


@dataclass(frozen=True)
class Helix:
    """The paper's helix reference (docs/controller.md §14.1), parametrised."""

    centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius_m: float = 0.5
    angular_rate_rps: float = 1.0
    phase_rad: float = 0.0
    climb_rate_mps: float = 0.5
    yaw_amplitude_rad: float = 1.0
    yaw_angular_rate_rps: float = 0.5
    duration_s: float = 30.0

    def position(self, t_s: float) -> tuple[float, float, float]:
        """y_d(t) [m] in W."""
        a = self.angular_rate_rps * t_s + self.phase_rad
        cx, cy, cz = self.centre_m
        return (cx + self.radius_m * math.sin(a), cy + self.radius_m * math.cos(a),
                cz + self.climb_rate_mps * t_s)

    def velocity(self, t_s: float) -> tuple[float, float, float]:
        """dy_d/dt [m/s]."""
        w = self.angular_rate_rps
        a = w * t_s + self.phase_rad
        return (self.radius_m * w * math.cos(a), -self.radius_m * w * math.sin(a), self.climb_rate_mps)

    def acceleration(self, t_s: float) -> tuple[float, float, float]:
        """d2y_d/dt2 [m/s^2]."""
        w = self.angular_rate_rps
        a = w * t_s + self.phase_rad
        return (-self.radius_m * w * w * math.sin(a), -self.radius_m * w * w * math.cos(a), 0.0)

    def yaw(self, t_s: float) -> float:
        """psi_d(t) [rad]."""
        return self.yaw_amplitude_rad * math.sin(self.yaw_angular_rate_rps * t_s)

    def yaw_rate(self, t_s: float) -> float:
        """dpsi_d/dt [rad/s]."""
        w = self.yaw_angular_rate_rps
        return self.yaw_amplitude_rad * w * math.cos(w * t_s)


class MissionSample(NamedTuple):
    """Everything the controllers need of the mission at one instant (computed once per tick
    for the whole fleet: every vehicle shares the helix and the envelope).

    t_s: mission time [s]; pos/vel/acc: y_d, dy_d/dt, d2y_d/dt2 in W without offset [m, m/s, m/s^2];
    yaw_rad: psi_d; margins: per axis (k_a, k_b, dk_a/dt, dk_b/dt) [m, m, m/s, m/s].
    """

    t_s: float
    pos_m: tuple[float, float, float]
    vel_mps: tuple[float, float, float]
    acc_mps2: tuple[float, float, float]
    yaw_rad: float
    margins: tuple[tuple[float, float, float, float], ...]


@dataclass(frozen=True)
class Mission:
    """A helix, its envelope per axis, and per-vehicle offsets (index = instance)."""

    helix: Helix
    envelope: tuple[AxisEnvelope, AxisEnvelope, AxisEnvelope]
    offsets_m: tuple[tuple[float, float, float], ...] = field(default_factory=tuple)
    _last_sample: MissionSample | None = field(default=None, init=False, repr=False, compare=False)

    def offset(self, instance: int) -> tuple[float, float, float]:
        if not self.offsets_m:
            return (0.0, 0.0, 0.0)
        return self.offsets_m[instance]

    def sample(self, t_s: float) -> MissionSample:
        """Reference, its derivatives, yaw and the three axes' margins at ``t_s``. The last sample
        is kept: a fleet in one process asks for the same instant once per vehicle (a pure
        function of ``t_s``, so the kept sample is the one it would compute)."""
        last = self._last_sample
        if last is not None and last.t_s == t_s:
            return last
        h = self.helix
        pos, vel = h.position(t_s), h.velocity(t_s)  # once per tick, shared by the three margins
        out = MissionSample(t_s, pos, vel, h.acceleration(t_s), h.yaw(t_s),
                            (self._margins(0, t_s, pos[0], vel[0]), self._margins(1, t_s, pos[1], vel[1]),
                             self._margins(2, t_s, pos[2], vel[2])))
        object.__setattr__(self, "_last_sample", out)
        return out

    def margins(self, axis: int, t_s: float) -> tuple[float, float, float, float]:
        """(k_a, k_b, dk_a/dt, dk_b/dt) [m, m/s] of docs/controller.md §8.1 on ``axis``.

        k_a = y_d - lower (room below the reference), k_b = upper - y_d (room above).
        Offsets cancel: both the reference and the bounds move with the vehicle's offset.
        """
        return self._margins(axis, t_s, self.helix.position(t_s)[axis], self.helix.velocity(t_s)[axis])

    def _margins(self, axis: int, t_s: float, yd: float, vd: float) -> tuple[float, float, float, float]:
        """``margins`` given the reference y_d [m] and its rate [m/s] on ``axis`` at ``t_s``."""
        env = self.envelope[axis]
        lo, up = env.lower, env.upper
        return (yd - lo.value(t_s), up.value(t_s) - yd, vd - lo.rate(t_s), up.rate(t_s) - vd)
