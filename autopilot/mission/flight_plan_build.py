"""Building flight plans from flight steps (pure): take-off, waypoint, helix, landing, return
to launch, speed change (segment types and joins: ``autopilot.mission.flight_plan``).

Steps carry positions in W (x North, y West, z Up) *with* the vehicle's offset, as the vehicle
flies them; the plan is built without the offset (``MissionSample`` convention). Every segment
but the helix starts and ends at rest or on a straight line, so joins are C2 by construction:

  * line (``_line``): from the cursor along a straight line with smooth speed changes:
    accelerate v0 -> vc, cruise at vc, decelerate vc -> v1. A speed change from va to vb is a
    quartic of position with speed va + (vb - va)(3 s^2 - 2 s^3), s = tau/T, acceleration 0 at
    both ends, peak acceleration 1.5 |vb - va|/T = ``accel_mps2``, distance (va + vb) T/2.
    vc = min(v_max, sqrt(((4/3) D a + v0^2 + v1^2)/2)) so that the changes fit into D;
  * turn: rest-to-rest minimum-jerk yaw change, peak rate 1.875 dpsi/T <= ``yaw_rate_rps``;
  * take-off: a spin-up hold on the ground (``spinup_s``), then a vertical line at ``climb_mps``;
  * helix entry: turn and line (transit envelope) to the entry start p_a, then the quintic from
    rest at p_a to the helix's p, v, a, yaw, yaw rate, yaw acceleration at t = 0 over
    T = entry_s, with p_a = p_h - v_h T/2 + a_h T^2/12 (the choice that makes the quintic's
    tau^5 coefficient zero: the lowest-order profile); exit: the mirror, from the helix end
    state to rest at p_e + v_e T/2 + a_e T^2/12. Both carry the margin blend;
  * landing: line down to ``flare_m`` above the ground ending at ``touchdown_mps``, constant
    ``touchdown_mps`` down to the ground (``FlightPlan.touchdown_s`` = when the reference reaches
    the ground plane), then a speed change to rest ``press_m`` below the ground: the reference
    ends at rest just under the ground so that the vehicle settles on it (the plant holds it at
    z = 0; thrust falls below the weight because the vehicle is above its reference).
A landing ends the plan: steps after it raise FlightPlanError.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence, Union

from autopilot.mission.flight_plan import (BlendMargin, FlightPlan, FlightPlanError, HelixSegment, PolySegment,
                                        RefState, TransitMargin, Vec3, nearest_horizontal, rest_state)
from contracts.mission import Mission


#: a take-off starting this close to the ground starts with the spin-up hold [m]
ON_GROUND_M = 0.1


@dataclass(frozen=True)
class PlanOptions:
    """Speeds [m/s], acceleration [m/s^2], heights [m], times [s] of the segments built here.

    transit_margin_m: the transit envelope k_a = k_b about the reference outside the helix;
    entry_s: duration of the helix entry and exit quintics (= their margin blend windows);
    takeoff_alt_m: NAV_TAKEOFF altitude above the ground when the item gives none;
    ground_z_m: the ground plane in W (the rigid plant's z = 0).
    """

    cruise_mps: float = 1.0
    climb_mps: float = 0.5
    descent_mps: float = 0.5
    accel_mps2: float = 0.5
    touchdown_mps: float = 0.2
    flare_m: float = 0.5
    press_m: float = 0.05
    takeoff_alt_m: float = 2.0
    transit_margin_m: float = 0.5
    entry_s: float = 4.0
    yaw_rate_rps: float = 0.5
    spinup_s: float = 1.0
    ground_z_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("cruise_mps", "climb_mps", "descent_mps", "accel_mps2", "touchdown_mps", "flare_m",
                     "press_m", "takeoff_alt_m", "transit_margin_m", "entry_s", "yaw_rate_rps"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise FlightPlanError(f"flight option {name}: must be > 0, got {v}")
        if not (math.isfinite(self.spinup_s) and self.spinup_s >= 0.0):
            raise FlightPlanError(f"flight option spinup_s: must be >= 0, got {self.spinup_s}")


class TakeoffStep(NamedTuple):
    """Climb vertically to W altitude ``altitude_m`` (None: the next helix entry's altitude, else
    ground + takeoff_alt_m)."""

    altitude_m: float | None = None
    seq: int | None = None


class WaypointStep(NamedTuple):
    """Fly to ``pos_w_m``, come to rest, hold ``hold_s`` once accepted (inside
    ``acceptance_m``; 0: the flight manager's default, NAV_ACC_RAD)."""

    pos_w_m: Vec3
    hold_s: float = 0.0
    seq: int | None = None
    acceptance_m: float = 0.0


class HelixStep(NamedTuple):
    mission: Mission
    seq: int | None = None


class LandStep(NamedTuple):
    """Land at W (x, y) (None: straight down from where the vehicle is)."""

    pos_xy_w_m: tuple[float, float] | None = None
    seq: int | None = None


class ReturnStep(NamedTuple):
    """Return over the nearest of the launch point and the rally points (build_plan) at the
    current altitude, then land."""

    seq: int | None = None


class SpeedStep(NamedTuple):
    cruise_mps: float
    seq: int | None = None


Step = Union[TakeoffStep, WaypointStep, HelixStep, LandStep, ReturnStep, SpeedStep]


def _at(p: Vec3, v: Vec3, yaw: float) -> RefState:
    return RefState(p, v, (0.0, 0.0, 0.0), yaw, 0.0, 0.0)


def helix_entry_start(helix: HelixSegment, entry_s: float) -> RefState:
    """Rest state p_a, psi_a from which the entry quintic reaches the helix start (module doc)."""
    s, T = helix.state(0.0), entry_s
    p = tuple(s.pos_m[n] - s.vel_mps[n] * T / 2.0 + s.acc_mps2[n] * T * T / 12.0 for n in range(3))
    yaw = s.yaw_rad - s.yaw_rate_rps * T / 2.0 + s.yaw_acc_rps2 * T * T / 12.0
    return rest_state(p, yaw)  # type: ignore[arg-type]


def helix_exit_end(helix: HelixSegment, entry_s: float) -> RefState:
    s, T = helix.state(helix.end_s), entry_s
    p = tuple(s.pos_m[n] + s.vel_mps[n] * T / 2.0 + s.acc_mps2[n] * T * T / 12.0 for n in range(3))
    yaw = s.yaw_rad + s.yaw_rate_rps * T / 2.0 + s.yaw_acc_rps2 * T * T / 12.0
    return rest_state(p, yaw)  # type: ignore[arg-type]


class _Builder:
    def __init__(self, start: RefState, opt: PlanOptions, offset_m: Vec3, launch_local: Vec3,
                 rally_local: Sequence[Vec3] = ()) -> None:
        self.opt = opt
        self.off = offset_m
        self.cur = start
        self.t = 0.0
        self.cruise = opt.cruise_mps
        self.segs: list = []
        self.reached: list[tuple[float, int]] = []
        self.waypoints: list[tuple[float, int, Vec3, float]] = []
        self.touchdown: float | None = None
        self.helix_t: float | None = None
        self.landed = False
        self.launch = launch_local
        self.returns = [launch_local, *rally_local]   # where a ReturnStep may go: launch, rally points
        self.ground = opt.ground_z_m - offset_m[2]
        self.transit = TransitMargin(opt.transit_margin_m)

    def local(self, p_w: Vec3) -> Vec3:
        return (p_w[0] - self.off[0], p_w[1] - self.off[1], p_w[2] - self.off[2])

    def add(self, label: str, T: float, b: RefState, margin=None) -> None:
        self.segs.append(PolySegment.between(label, self.t, T, self.cur, b, margin or self.transit))
        self.t += T
        self.cur = b

    def mark(self, seq: int | None) -> None:
        if seq is not None:
            self.reached.append((self.t, seq))

    def hold(self, label: str, T: float) -> None:
        if T > 0.0:
            self.add(label, T, rest_state(self.cur.pos_m, self.cur.yaw_rad))

    def turn(self, yaw: float) -> None:
        d = yaw - self.cur.yaw_rad
        if abs(d) > 1e-9:
            self.add("turn", max(1.875 * abs(d) / self.opt.yaw_rate_rps, 0.5), rest_state(self.cur.pos_m, yaw))

    def line(self, label: str, target: Vec3, v_max: float, v0: float = 0.0, v1: float = 0.0) -> None:
        """Straight line from the cursor (speed v0 along the line) to ``target`` (speed v1)."""
        p0 = self.cur.pos_m
        d = [target[n] - p0[n] for n in range(3)]
        D = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        if D < 1e-9:
            return
        u = (d[0] / D, d[1] / D, d[2] / D)
        a = self.opt.accel_mps2
        yaw = self.cur.yaw_rad

        def point(s: float, v: float) -> RefState:
            return _at((p0[0] + u[0] * s, p0[1] + u[1] * s, p0[2] + u[2] * s), (u[0] * v, u[1] * v, u[2] * v), yaw)

        vc = min(v_max, math.sqrt(((4.0 / 3.0) * D * a + v0 * v0 + v1 * v1) / 2.0))
        if vc < max(v0, v1) - 1e-12:  # too short for the speed changes: one change v0 -> v1
            self.add(label, 2.0 * D / (v0 + v1), point(D, v1))
            return
        s = 0.0
        if vc - v0 > 1e-12:
            T = 1.5 * (vc - v0) / a
            s += 0.5 * (v0 + vc) * T
            self.add(label, T, point(s, vc))
        T1 = 1.5 * (vc - v1) / a if vc - v1 > 1e-12 else 0.0
        cruise = D - s - 0.5 * (vc + v1) * T1
        if cruise > 1e-9:
            s += cruise
            self.add(label, cruise / vc, point(s, vc))
        if T1 > 0.0:
            self.add(label, T1, point(D, v1))

    # ----------------------------------------------------------------------- steps

    def takeoff(self, st: TakeoffStep, nxt: Step | None) -> None:
        if self.cur.pos_m[2] <= self.ground + ON_GROUND_M:  # measured on the ground (noise: cm)
            self.hold("spin-up", self.opt.spinup_s)
        if st.altitude_m is not None:
            z = st.altitude_m - self.off[2]
        elif isinstance(nxt, HelixStep):
            z = helix_entry_start(HelixSegment(nxt.mission), self.opt.entry_s).pos_m[2]
        else:
            z = self.ground + self.opt.takeoff_alt_m
        if z <= self.ground + 0.1:
            raise FlightPlanError(f"take-off altitude {z + self.off[2]:.3f} m is not above the ground "
                                  f"({self.opt.ground_z_m} m) by 0.1 m")
        x, y, _ = self.cur.pos_m
        self.line("takeoff", (x, y, z), self.opt.climb_mps)
        self.mark(st.seq)

    def helix(self, st: HelixStep) -> None:
        if self.helix_t is not None:
            raise FlightPlanError("a plan flies at most one helix")
        seg = HelixSegment(st.mission)
        T = self.opt.entry_s
        a = helix_entry_start(seg, T)
        if a.pos_m[2] <= self.ground:
            raise FlightPlanError(f"the helix entry starts at z = {a.pos_m[2] + self.off[2]:.3f} m, "
                                  f"not above the ground")
        self.turn(a.yaw_rad)
        self.line("transit", a.pos_m, self.cruise)
        self.cur = a  # exactly at rest at p_a (the line ends there up to rounding)
        h0 = seg.state(0.0)
        m0 = st.mission.sample(0.0).margins
        self.segs.append(PolySegment.between("entry", self.t, T, a, h0,
                                             BlendMargin(self.opt.transit_margin_m, m0, self.t + T, self.t,
                                                         self.t + T, True)))
        self.t += T
        self.helix_t = self.t
        self.segs.append(seg)  # re-timed to plan time 0 by the final shift
        self.t += seg.duration_s
        self.mark(st.seq)
        e = seg.state(seg.end_s)
        x = helix_exit_end(seg, T)
        mD = st.mission.sample(seg.end_s).margins
        self.cur = e
        self.add("exit", T, x, BlendMargin(self.opt.transit_margin_m, mD, self.t, self.t, self.t + T, False))

    def land(self, st: LandStep) -> None:
        o = self.opt
        x, y, z = self.cur.pos_m
        if st.pos_xy_w_m is not None:
            x, y = st.pos_xy_w_m[0] - self.off[0], st.pos_xy_w_m[1] - self.off[1]
            self.line("transit", (x, y, z), self.cruise)
        g = self.ground
        if z - g > o.flare_m:
            self.line("descent", (x, y, g + o.flare_m), o.descent_mps, 0.0, o.touchdown_mps)
            self.line("touchdown", (x, y, g), o.touchdown_mps, o.touchdown_mps, o.touchdown_mps)
        else:
            self.line("touchdown", (x, y, g), o.touchdown_mps, 0.0, o.touchdown_mps)
        self.touchdown = self.t
        self.line("settle", (x, y, g - o.press_m), o.touchdown_mps, o.touchdown_mps, 0.0)
        self.cur = rest_state((x, y, g - o.press_m), self.cur.yaw_rad)
        self.mark(st.seq)
        self.landed = True

    def step(self, st: Step, nxt: Step | None) -> None:
        if self.landed:
            raise FlightPlanError(f"item {st.seq} follows the landing: a landing ends the plan")
        if isinstance(st, TakeoffStep):
            self.takeoff(st, nxt)
        elif isinstance(st, WaypointStep):
            target = self.local(st.pos_w_m)
            self.line("waypoint", target, self.cruise)
            if st.seq is not None:
                self.waypoints.append((self.t, st.seq, target, st.acceptance_m))
            self.hold("hold", st.hold_s)
            self.mark(st.seq)
        elif isinstance(st, HelixStep):
            self.helix(st)
        elif isinstance(st, LandStep):
            self.land(st)
        elif isinstance(st, ReturnStep):
            x, y, _ = self.returns[nearest_horizontal(self.cur.pos_m, self.returns)]
            self.line("return", (x, y, self.cur.pos_m[2]), self.cruise)
            self.land(LandStep(None, st.seq))
        elif isinstance(st, SpeedStep):
            if math.isnan(st.cruise_mps):  # DO_CHANGE_SPEED without a speed: no change
                self.mark(st.seq)
                return
            if not (math.isfinite(st.cruise_mps) and st.cruise_mps > 0.0):
                raise FlightPlanError(f"item {st.seq}: cruise speed must be > 0 m/s, got {st.cruise_mps}")
            self.cruise = st.cruise_mps
            self.mark(st.seq)
        else:
            raise FlightPlanError(f"unknown flight step {st!r}")


def build_plan(steps: Sequence[Step], rest_pos_w_m: Vec3, rest_yaw_rad: float,
               options: PlanOptions = PlanOptions(), offset_m: Vec3 = (0.0, 0.0, 0.0),
               rally_w_m: Sequence[Vec3] = ()) -> FlightPlan:
    """The plan that flies ``steps`` in order from rest at ``rest_pos_w_m`` (W, with offset) and
    heading ``rest_yaw_rad``; plan time 0 = helix start if the steps contain a helix, else the
    start. A ReturnStep goes to the nearest (from where it starts) of the launch point (the rest
    position) and the rally points ``rally_w_m`` (W), PX4's RTL_TYPE 0."""
    if not steps:
        raise FlightPlanError("no flight steps")
    off = (float(offset_m[0]), float(offset_m[1]), float(offset_m[2]))
    start = rest_state((rest_pos_w_m[0] - off[0], rest_pos_w_m[1] - off[1], rest_pos_w_m[2] - off[2]), rest_yaw_rad)
    rally = [(r[0] - off[0], r[1] - off[1], r[2] - off[2]) for r in rally_w_m]
    b = _Builder(start, options, off, start.pos_m, rally)
    for k, st in enumerate(steps):
        b.step(st, steps[k + 1] if k + 1 < len(steps) else None)
    if not b.segs:
        b.hold("hold", 1.0)
    shift = -b.helix_t if b.helix_t is not None else 0.0
    segs = tuple(s.shifted(shift) if not isinstance(s, HelixSegment) else s for s in b.segs)
    return FlightPlan(segs, tuple((t + shift, q) for t, q in b.reached),
                      None if b.touchdown is None else b.touchdown + shift,
                      tuple((t + shift, q, p, r) for t, q, p, r in b.waypoints))


def hexafleet_steps(mission: Mission, helix_seq: int | None, takeoff: bool = True, land: bool = True) -> list[Step]:
    """Take-off -> helix -> landing (either end optional) for a hexafleet Mission."""
    steps: list[Step] = [TakeoffStep()] if takeoff else []
    steps.append(HelixStep(mission, helix_seq))
    if land:
        steps.append(LandStep())
    return steps


def helix_only_plan(mission: Mission, helix_seq: int | None) -> FlightPlan:
    """The helix alone from plan time 0 (a vehicle already at the helix start), then a frozen hold
    at its end: bit-identical with flying ``Mission.sample`` directly."""
    seg = HelixSegment(mission)
    return FlightPlan((seg,), () if helix_seq is None else ((seg.end_s, helix_seq),))


def stop_plan(steps: Sequence[Step], current: RefState, current_margins, options: PlanOptions,
              offset_m: Vec3, launch_w_m: Vec3) -> FlightPlan:
    """From the current reference ``current`` (without offset, possibly moving): a quintic stop
    to rest at p + v T/2 + a T^2/12 (T = max(entry_s, 1.5 |v|/accel)), its margins blended from
    ``current_margins`` (the current (k_a, k_b, rates) per axis) into the transit envelope, then
    ``steps``. Plan time 0 = the switch; the launch point ``launch_w_m`` (W) serves ReturnStep."""
    off = (float(offset_m[0]), float(offset_m[1]), float(offset_m[2]))
    launch = (launch_w_m[0] - off[0], launch_w_m[1] - off[1], launch_w_m[2] - off[2])
    speed = math.sqrt(sum(v * v for v in current.vel_mps))
    T = max(options.entry_s, 1.5 * speed / options.accel_mps2)
    p = tuple(current.pos_m[n] + current.vel_mps[n] * T / 2.0 + current.acc_mps2[n] * T * T / 12.0
              for n in range(3))
    yaw = current.yaw_rad + current.yaw_rate_rps * T / 2.0 + current.yaw_acc_rps2 * T * T / 12.0
    b = _Builder(current, options, off, launch)
    anchor = tuple((float(m[0]), float(m[1]), float(m[2]), float(m[3])) for m in current_margins)
    b.add("stop", T, rest_state(p, yaw), BlendMargin(options.transit_margin_m, anchor, 0.0, 0.0, T, False))
    for k, st in enumerate(steps):
        b.step(st, steps[k + 1] if k + 1 < len(steps) else None)
    return FlightPlan(tuple(b.segs), tuple(b.reached), b.touchdown)
