"""Flight plans: a mission flown as a sequence of smooth reference segments (pure).

The barrier controller (docs/controller.md §8.2) needs a smooth reference y_d with its rate and
acceleration (ẏ_d, ÿ_d fed forward, §8.5) and margins k_a, k_b > 0 with their rates
(k̇ enter c̄ of eq. 31). A flight (take-off, transit, the helix, landing) is therefore a plan of
segments that join C2: position, velocity and acceleration are continuous at every junction.

Time: plan time t [s]. With a helix, t = 0 is the helix start and t = mission time of
``contracts.mission`` (the take-off runs at negative t); without one, t = 0 is the start
of the plan. Frames: W (x North, y West, z Up), *without* the vehicle's offset delta_i, exactly
like ``MissionSample.pos_m`` (the controller subtracts its offset from the measured position).

Segments:
  * ``PolySegment``: one quintic per axis (x, y, z, yaw) on [start, start + duration]; built
    from boundary states (p, v, a) at both ends (minimum-jerk / quintic joins);
  * ``HelixSegment``: the mission's helix on [0, duration]; its sample *is* ``Mission.sample``
    (bit-identical with the helix-only runs).
Profiles built from them (``autopilot.mission.flight_plan_build``): straight lines with smooth
speed changes (accelerate / cruise / decelerate, each speed change a quartic "smoothstep" of the
speed with zero acceleration at both ends, peak acceleration 1.5 Δv/T), rest-to-rest turns, the
helix entry (quintic from rest to the helix's initial p, v, a and yaw, yaw rate, yaw acceleration)
and exit (quintic from the helix's end state to rest), and the landing descent.

Margins outside the helix: the *transit envelope*, a constant margin ``k_a = k_b = transit_m``
about the reference (zero rates). Around the helix the margins are blended (``BlendMargin``)
between the transit margin and an anchor function f of the helix's own margins,
    f(t) = k_h + k̇_h tau_c tanh((t - t_h)/tau_c),  tau_c = min(window, 0.5 k_h/|k̇_h|),
so f(t_h) = k_h, f'(t_h) = k̇_h and f stays in (0.5 k_h, 1.5 k_h). With the quintic smoothstep
w (w' = w'' = 0 at both window ends) k = (1 - w) transit + w f is a convex combination of
positive values (so k > 0) and is C1 (indeed C2) at both window ends: k_a, k_b never jump.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import NamedTuple, Union

from contracts.config_error import ConfigError
from contracts.mission import Mission, MissionSample

Vec3 = tuple[float, float, float]
Margins = tuple[float, float, float, float]  # (k_a, k_b, dk_a/dt, dk_b/dt) [m, m, m/s, m/s]


class FlightPlanError(ConfigError):
    """A plan that cannot be built (bad option, unreachable item); one line naming the reason."""


class RefState(NamedTuple):
    """Full reference at one instant: y_d, ẏ_d, ÿ_d in W without offset [m, m/s, m/s^2] and
    psi_d, its rate and acceleration [rad, rad/s, rad/s^2]."""

    pos_m: Vec3
    vel_mps: Vec3
    acc_mps2: Vec3
    yaw_rad: float
    yaw_rate_rps: float
    yaw_acc_rps2: float


def nearest_horizontal(pos_m, points) -> int:
    """Index of the point of ``points`` nearest to ``pos_m`` in (x, y) (the first of equals)."""
    return min(range(len(points)), key=lambda k: math.hypot(points[k][0] - pos_m[0], points[k][1] - pos_m[1]))


def rest_state(pos_m: Vec3, yaw_rad: float) -> RefState:
    """At rest at ``pos_m`` with heading ``yaw_rad``."""
    return RefState((float(pos_m[0]), float(pos_m[1]), float(pos_m[2])), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                    float(yaw_rad), 0.0, 0.0)


# ----------------------------------------------------------------------------- quintics

def quintic_coeffs(p0: float, v0: float, a0: float, p1: float, v1: float, a1: float,
                   duration_s: float) -> tuple[float, float, float, float, float, float]:
    """c0..c5 of p(tau) = sum c_k tau^k on [0, T] with p, p', p'' = (p0, v0, a0) at 0 and
    (p1, v1, a1) at T (the unique quintic; minimum jerk between those states)."""
    T = duration_s
    if not T > 0.0:
        raise FlightPlanError(f"segment duration must be > 0 s, got {T}")
    h = p1 - p0 - v0 * T - 0.5 * a0 * T * T
    dv = v1 - v0 - a0 * T
    da = a1 - a0
    return (p0, v0, 0.5 * a0,
            (10.0 * h - 4.0 * dv * T + 0.5 * da * T * T) / T ** 3,
            (-15.0 * h + 7.0 * dv * T - da * T * T) / T ** 4,
            (6.0 * h - 3.0 * dv * T + 0.5 * da * T * T) / T ** 5)


def _poly(c: tuple[float, ...], tau: float) -> tuple[float, float, float]:
    """(p, p', p'') of a quintic at tau (Horner)."""
    c0, c1, c2, c3, c4, c5 = c
    p = ((((c5 * tau + c4) * tau + c3) * tau + c2) * tau + c1) * tau + c0
    v = (((5.0 * c5 * tau + 4.0 * c4) * tau + 3.0 * c3) * tau + 2.0 * c2) * tau + c1
    a = ((20.0 * c5 * tau + 12.0 * c4) * tau + 6.0 * c3) * tau + 2.0 * c2
    return p, v, a


def smoothstep5(sigma: float) -> tuple[float, float]:
    """(w, dw/dsigma) of w = 10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (clamped outside)."""
    if sigma <= 0.0:
        return 0.0, 0.0
    if sigma >= 1.0:
        return 1.0, 0.0
    s2 = sigma * sigma
    return s2 * sigma * (10.0 + sigma * (-15.0 + 6.0 * sigma)), 30.0 * s2 * (1.0 - sigma) ** 2


# ----------------------------------------------------------------------------- margins

@dataclass(frozen=True)
class TransitMargin:
    """The transit envelope: k_a = k_b = margin_m on every axis, zero rates."""

    margin_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.margin_m) and self.margin_m > 0.0):
            raise FlightPlanError(f"transit margin must be > 0 m, got {self.margin_m}")

    def margins(self, t_s: float) -> tuple[Margins, Margins, Margins]:
        k = self.margin_m
        m = (k, k, 0.0, 0.0)
        return (m, m, m)


def _anchor(k: float, dk: float, dt: float, window_s: float) -> tuple[float, float]:
    """(f, f') of f(t_h + dt) = k + dk tau_c tanh(dt/tau_c) (module docstring)."""
    if dk == 0.0:
        return k, 0.0
    tau_c = min(window_s, 0.5 * k / abs(dk))
    th = math.tanh(dt / tau_c)
    return k + dk * tau_c * th, dk * (1.0 - th * th)


@dataclass(frozen=True)
class BlendMargin:
    """Transit margin <-> helix margins over the window [start_s, end_s] (module docstring).

    anchor: the helix margins per axis at ``anchor_s`` (= end_s when entering the helix,
    = start_s when leaving it); ``into``: True when the helix follows the window.
    """

    transit_m: float
    anchor: tuple[Margins, Margins, Margins]
    anchor_s: float
    start_s: float
    end_s: float
    into: bool

    def __post_init__(self) -> None:
        if not self.transit_m > 0.0 or not self.end_s > self.start_s:
            raise FlightPlanError(f"margin blend needs a positive margin and window, got {self.transit_m} m, "
                                  f"[{self.start_s}, {self.end_s}] s")
        for m in self.anchor:
            if not (m[0] > 0.0 and m[1] > 0.0):
                raise FlightPlanError(f"helix margins at t = {self.anchor_s:g} s must be > 0, got {m[:2]}")

    def margins(self, t_s: float) -> tuple[Margins, Margins, Margins]:
        width = self.end_s - self.start_s
        w, dw = smoothstep5((t_s - self.start_s) / width)
        dw /= width
        if not self.into:
            w, dw = 1.0 - w, -dw
        dt = t_s - self.anchor_s
        K = self.transit_m
        out = []
        for ka, kb, dka, dkb in self.anchor:
            fa, dfa = _anchor(ka, dka, dt, width)
            fb, dfb = _anchor(kb, dkb, dt, width)
            out.append(((1.0 - w) * K + w * fa, (1.0 - w) * K + w * fb,
                        dw * (fa - K) + w * dfa, dw * (fb - K) + w * dfb))
        return (out[0], out[1], out[2])


MarginLaw = Union[TransitMargin, BlendMargin]


# ----------------------------------------------------------------------------- segments

@dataclass(frozen=True)
class PolySegment:
    """Quintics for x, y, z, yaw on [start_s, start_s + duration_s] (tau = t - start_s)."""

    label: str
    start_s: float
    duration_s: float
    coeffs: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]
    margin: MarginLaw

    @classmethod
    def between(cls, label: str, start_s: float, duration_s: float, a: RefState, b: RefState,
                margin: MarginLaw) -> "PolySegment":
        """The quintic segment from state ``a`` (at start_s) to state ``b`` (duration_s later)."""
        c = tuple(quintic_coeffs(a.pos_m[n], a.vel_mps[n], a.acc_mps2[n], b.pos_m[n], b.vel_mps[n],
                                 b.acc_mps2[n], duration_s) for n in range(3))
        cy = quintic_coeffs(a.yaw_rad, a.yaw_rate_rps, a.yaw_acc_rps2, b.yaw_rad, b.yaw_rate_rps,
                            b.yaw_acc_rps2, duration_s)
        return cls(label, start_s, duration_s, (c[0], c[1], c[2], cy), margin)

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def shifted(self, dt_s: float) -> "PolySegment":
        m = self.margin
        if isinstance(m, BlendMargin):
            m = BlendMargin(m.transit_m, m.anchor, m.anchor_s + dt_s, m.start_s + dt_s, m.end_s + dt_s, m.into)
        return PolySegment(self.label, self.start_s + dt_s, self.duration_s, self.coeffs, m)

    def state(self, t_s: float) -> RefState:
        tau = min(max(t_s - self.start_s, 0.0), self.duration_s)
        x, y, z, w = (_poly(c, tau) for c in self.coeffs)
        return RefState((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]), w[0], w[1], w[2])

    def sample(self, t_s: float) -> MissionSample:
        s = self.state(t_s)
        return MissionSample(t_s, s.pos_m, s.vel_mps, s.acc_mps2, s.yaw_rad, self.margin.margins(t_s))


@dataclass(frozen=True)
class HelixSegment:
    """The mission's helix on plan time [0, duration] (plan time = mission time)."""

    mission: Mission
    label: str = "helix"
    start_s: float = 0.0

    @property
    def duration_s(self) -> float:
        return self.mission.helix.duration_s

    @property
    def end_s(self) -> float:
        return self.mission.helix.duration_s

    def shifted(self, dt_s: float) -> "HelixSegment":
        if dt_s != 0.0:
            raise FlightPlanError("the helix segment is anchored at plan time 0")
        return self

    def state(self, t_s: float) -> RefState:
        h = self.mission.helix
        w = h.yaw_angular_rate_rps
        return RefState(h.position(t_s), h.velocity(t_s), h.acceleration(t_s), h.yaw(t_s), h.yaw_rate(t_s),
                        -h.yaw_amplitude_rad * w * w * math.sin(w * t_s))

    def sample(self, t_s: float) -> MissionSample:
        return self.mission.sample(t_s)


Segment = Union[PolySegment, HelixSegment]


@dataclass(frozen=True)
class FlightPlan:
    """Contiguous segments; ``reached``: (plan time, mission item seq) to announce, in order;
    ``waypoints``: (arrival plan time, seq, position without offset, acceptance radius [m], 0 =
    the flight manager's default) of each waypoint, where the reference comes to rest on it.

    ``touchdown_s``: plan time at which a landing reference reaches the ground (None: the plan
    does not land). Before the first segment the plan holds its first state; after the last it
    holds the final position and yaw with zero rates and the final margins with zero rates.
    """

    segments: tuple[Segment, ...]
    reached: tuple[tuple[float, int], ...] = ()
    touchdown_s: float | None = None
    waypoints: tuple[tuple[float, int, Vec3, float], ...] = ()
    _starts: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _final: MissionSample = field(init=False, repr=False, compare=False)
    _end_s: float = field(init=False, repr=False, compare=False)   # end_s, read every tick

    def __post_init__(self) -> None:
        if not self.segments:
            raise FlightPlanError("a flight plan needs at least one segment")
        for a, b in zip(self.segments, self.segments[1:]):
            if abs(a.end_s - b.start_s) > 1e-9:
                raise FlightPlanError(f"segments {a.label!r} and {b.label!r} do not join in time "
                                      f"({a.end_s} s vs {b.start_s} s)")
        object.__setattr__(self, "_starts", tuple(s.start_s for s in self.segments))
        object.__setattr__(self, "_end_s", self.segments[-1].end_s)
        last = self.segments[-1]
        s = last.sample(last.end_s)
        object.__setattr__(self, "_final", MissionSample(s.t_s, s.pos_m, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                                         s.yaw_rad, tuple((m[0], m[1], 0.0, 0.0)
                                                                          for m in s.margins)))

    @property
    def begin_s(self) -> float:
        return self.segments[0].start_s

    @property
    def end_s(self) -> float:
        return self.segments[-1].end_s

    @property
    def helix(self) -> HelixSegment | None:
        for s in self.segments:
            if isinstance(s, HelixSegment):
                return s
        return None

    def segment_at(self, t_s: float) -> Segment:
        k = bisect.bisect_right(self._starts, t_s) - 1
        return self.segments[max(0, min(k, len(self.segments) - 1))]

    def state(self, t_s: float) -> RefState:
        """Full reference at plan time ``t_s`` (held outside [begin_s, end_s])."""
        if t_s >= self.end_s:
            f = self._final
            return RefState(f.pos_m, f.vel_mps, f.acc_mps2, f.yaw_rad, 0.0, 0.0)
        return self.segment_at(max(t_s, self.begin_s)).state(max(t_s, self.begin_s))

    def sample(self, t_s: float) -> MissionSample:
        """What the controller flies at plan time ``t_s`` (frozen hold after the end)."""
        if t_s >= self._end_s:
            return self._final
        seg = self.segment_at(t_s)
        return seg.sample(max(t_s, self.begin_s))
