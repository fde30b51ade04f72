"""Arming, flight mode and mission progress of one vehicle, on sim time (pure).

The ground link (wall time, its own thread) turns MAVLink into events; the lockstep loop hands
them to ``FlightManager.apply`` once per tick, then asks ``reference`` what to fly, giving the
vehicle's measured pose (position, yaw, on the ground). What is flown is a ``FlightPlan``
(autopilot/mission/flight_plan.py): smooth segments joined C2 with their margins. Rules:
  * disarmed: the controller is idle (actuators zero: rotors stopped, channel inputs zero) and its
    state is reset, so every flight starts from the controller's initial state;
  * armed, not started (READY): idle as well, motors at their minimum speed in rotor mode;
  * MISSION (MISSION_START, or DO_SET_MODE AUTO.MISSION), planned at the first tick after the
    start from the vehicle's pose then:
      - ordinary items (NAV_TAKEOFF, NAV_WAYPOINT, DO_CHANGE_SPEED, NAV_LAND, NAV_RETURN_TO_LAUNCH,
        with the helix block at its seq if the plan has one) are flown in seq order;
      - a hexafleet plan (helix only) from the ground: take-off -> helix -> landing
        (``takeoff`` / ``land`` switch either end off); plan time t = 0 at the helix start,
        so the take-off runs at negative mission time;
      - a hexafleet plan in the air (the vehicle already at the helix start, or the paper plant,
        which has no ground): the helix from t = 0 at the start tick, then HOLD frozen at the
        helix end (zero derivatives, margins frozen at their end values);
    MISSION_ITEM_REACHED for each item when the reference completes it (the helix at its end, a
    landing when the reference comes to rest); a waypoint is *accepted* when the measured
    position is inside its acceptance radius (item param2, else ``acceptance_m`` = NAV_ACC_RAD)
    once the reference has come to rest on it: until then the plan's clock waits there (the
    reference rests on the waypoint, so nothing jumps), then the hold time runs, then
    MISSION_ITEM_REACHED and the next leg — progress by position, not by a timer. The helix
    keeps its own timing;
  * a plan that lands ends when the vehicle has been on the ground for ``TOUCHDOWN_CONFIRM_S``
    after its reference reached the ground: the vehicle disarms (and waits disarmed);
  * TAKEOFF (NAV_TAKEOFF or the mode): from the ground, climb to the altitude (or
    ``options.takeoff_alt_m``) and hold; LAND (NAV_LAND or the mode): stop, descend, touch down,
    disarm; RTL: stop, return to the nearest of home and the rally points (autopilot/mission/rally.py,
    PX4's RTL_TYPE 0) at the current altitude, land; HOLD: stop. "Stop" is a quintic from
    the current reference state (p, v, a, yaw, rate, acceleration) to rest, its margins blended
    from the current ones into the transit envelope, so nothing jumps;
  * home (``home_w_m``) is where the vehicle armed, as PX4 sets it; before the first arming,
    where it was at its first state (a vehicle waits at rest; a home that followed the
    measurement noise would move every tick);
  * a new plan replaces the mission only while not flying one (the ground link answers DENIED
    to uploads meanwhile); disarming in flight needs force (the command machine asks for it).
``autostart`` (used by ``hexa-fleet run``) arms and starts the mission at the first tick, which
is what the in-process runner does.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, NamedTuple, Sequence

from autopilot.mission.flight_plan import FlightPlan, FlightPlanError, RefState, Vec3
from autopilot.mission.flight_plan_build import (LandStep, PlanOptions, ReturnStep, Step, TakeoffStep, build_plan,
                                              helix_only_plan, hexafleet_steps, stop_plan)
from autopilot.mission.nav_plan import GeoHome, steps_from_items
from autopilot.mission.rally import return_target
from autopilot.ground.command_protocol import (ArmRequested, LandRequested, MissionStartRequested, ModeRequested,
                                               TakeoffRequested)
from contracts.ground.modes import FlightMode
from contracts.mission import Mission, MissionSample, mission_time_s

#: on the ground this long after the landing reference reached it = landed [s]
TOUCHDOWN_CONFIRM_S = 0.5


class VehiclePose(NamedTuple):
    """The measured pose the manager plans from: W position [m], yaw [rad], ground contact."""

    pos_w_m: Vec3
    yaw_rad: float
    on_ground: bool


@dataclass
class FlightManager:
    mission: Mission | None
    autostart: bool = False
    helix_seq: int = 0
    nav_items: tuple = ()
    options: PlanOptions = field(default_factory=PlanOptions)
    takeoff: bool = True
    land: bool = True
    home: GeoHome = field(default_factory=GeoHome)
    offset_m: Vec3 = (0.0, 0.0, 0.0)   # the controller's offset delta_i (plans are built without it)
    # a mission start waits for the next multiple of this sim time [us] (0: at once), so that a
    # fleet started by one ground-station command begins its plans on the same tick
    start_quantum_us: int = 0
    acceptance_m: float = 2.0   # NAV_ACC_RAD: waypoint acceptance radius when the item gives none [m]
    # a hexafleet plan from the ground starts its helix this long after the mission start, the
    # spin-up hold lengthened to make it so (0: as soon as the take-off allows) [s]: a fleet started
    # together then enters the helix on one tick whatever each vehicle measured at rest
    helix_lead_s: float = 0.0
    # the helix lead of an uploaded mission (the ground station's plan, not the scenario's): the
    # same function of the mission in every vehicle (None: ``helix_lead_s`` for every mission)
    helix_lead_of: Callable[[Mission], float] | None = None
    rally_w_m: tuple = ()       # the RALLY plan's points (W) a return may go to
    home_w_m: Vec3 | None = None  # where the vehicle armed (before the first arming: where it rests)
    armed: bool = False
    mode: FlightMode = FlightMode.READY
    started_us: int | None = None
    done: bool = False
    landed: bool = False
    plan: FlightPlan | None = None
    notes: list[str] = field(default_factory=list)   # one-line reports for STATUSTEXT / the log
    reached: list[int] = field(default_factory=list)  # MISSION_ITEM_REACHED seqs to announce
    _pending: list = field(default_factory=list)      # requests that need the pose (planned next tick)
    _next_reached: int = 0
    _next_wp: int = 0
    _paused_s: float = 0.0   # plan time the clock waited at waypoints not yet accepted
    _ground_us: int | None = None
    _launch_w: Vec3 | None = None
    _first_tick: bool = True
    _was_armed: bool = False

    @property
    def flying_mission(self) -> bool:
        return self.mode is FlightMode.MISSION and self.plan is not None and not self.done

    def set_plan(self, mission: Mission | None, helix_seq: int = 0, nav_items: Sequence = ()) -> None:
        if self.flying_mission:
            self.notes.append("plan change ignored while flying a mission")
            return
        self.mission = mission
        self.helix_seq = helix_seq
        self.nav_items = tuple(nav_items)

    def apply(self, event: object, time_us: int) -> None:
        if isinstance(event, ArmRequested):
            self.armed = event.arm
            if not event.arm:
                self._idle()
            self.notes.append("armed" if event.arm else "disarmed")
        elif isinstance(event, MissionStartRequested) or (
                isinstance(event, ModeRequested) and event.mode is FlightMode.MISSION):
            if self.mission is None and not self.nav_items:
                self.notes.append("mission start ignored: no mission")
                return
            self.armed = True  # MISSION_START on a disarmed vehicle is refused by the command machine
            self._pending.append(FlightMode.MISSION)
        elif isinstance(event, TakeoffRequested):
            self._pending.append((FlightMode.TAKEOFF, event.altitude_m))
        elif isinstance(event, LandRequested):
            self._pending.append(FlightMode.LAND)
        elif isinstance(event, ModeRequested):
            if event.mode is FlightMode.TAKEOFF:
                self._pending.append((FlightMode.TAKEOFF, None))
            elif event.mode in (FlightMode.LAND, FlightMode.RTL, FlightMode.HOLD):
                self._pending.append(event.mode)
            else:
                self.mode = event.mode
                self.notes.append(f"mode {event.mode.name}")

    # ------------------------------------------------------------------ planning

    def _idle(self) -> None:
        self.mode, self.started_us, self.done, self.plan = FlightMode.READY, None, False, None
        self._pending.clear()
        self._ground_us = None

    def _fly(self, plan: FlightPlan, mode: FlightMode, time_us: int, note: str) -> None:
        self.plan, self.mode, self.started_us, self.done, self.landed = plan, mode, time_us, False, False
        self._next_reached = self._next_wp = 0
        self._paused_s = 0.0
        self._ground_us = None
        self.notes.append(note)

    def _current(self, time_us: int) -> RefState | None:
        if self.plan is None or self.started_us is None:
            return None
        return self.plan.state(self._plan_t(time_us))

    def _plan_t(self, time_us: int) -> float:
        assert self.plan is not None and self.started_us is not None
        return mission_time_s(time_us, self.started_us) + self.plan.begin_s - self._paused_s

    def _handle(self, req, time_us: int, pose: VehiclePose) -> None:
        if self._launch_w is None:
            self._launch_w = pose.pos_w_m
        try:
            if req is FlightMode.MISSION:
                self._start_mission(time_us, pose)
                return
            cur = self._current(time_us)
            cur_margins = self.plan.sample(self._plan_t(time_us)).margins if cur is not None else None
            if isinstance(req, tuple):  # take-off
                if not self.armed or not pose.on_ground or cur is not None and not self.landed:
                    self.notes.append("take-off ignored: " + ("not armed" if not self.armed else "not on the ground"))
                    return
                self._launch_w = pose.pos_w_m
                plan = build_plan([TakeoffStep(req[1])], pose.pos_w_m, pose.yaw_rad, self.options, self.offset_m)
                self._fly(plan, FlightMode.TAKEOFF, time_us, "taking off")
                return
            if cur is None or self.landed:
                self.notes.append(f"{req.name} ignored: not flying")
                return
            steps: list[Step] = {FlightMode.LAND: [LandStep()], FlightMode.RTL: [ReturnStep()],
                                 FlightMode.HOLD: []}[req]
            home = self.home_w_m or self._launch_w or pose.pos_w_m
            target, rally = return_target(pose.pos_w_m, home, self.rally_w_m)
            plan = stop_plan(steps, cur, cur_margins, self.options, self.offset_m, target)
            where = "" if req is not FlightMode.RTL else (
                " to home" if rally is None else f" to rally point {rally + 1} ({target[0]:.1f}, {target[1]:.1f}) m")
            self._fly(plan, req, time_us, f"mode {req.name}{where}")
        except FlightPlanError as err:
            self.notes.append(f"{getattr(req, 'name', 'TAKEOFF')} refused: {err}")

    def mission_plan(self, pose: VehiclePose, mission: Mission | None, nav_items: Sequence, helix_seq: int,
                     offset_m: Vec3, rally_w_m: Sequence[Vec3] = ()) -> FlightPlan | None:
        """The plan a mission start from ``pose`` flies for this plan (None: no plan); raises
        FlightPlanError when it cannot be flown. Reads only the manager's fixed configuration
        (options, home, take-off/landing, helix lead), so the ground link may ask it, from its own
        thread, whether an uploaded plan or a mode change can be flown."""
        if nav_items:
            steps = steps_from_items(nav_items, self.home, mission, helix_seq)
            return build_plan(steps, pose.pos_w_m, pose.yaw_rad, self.options, offset_m, rally_w_m)
        if mission is not None and pose.on_ground and (self.takeoff or self.land):
            steps = hexafleet_steps(mission, helix_seq, self.takeoff, self.land)
            plan = build_plan(steps, pose.pos_w_m, pose.yaw_rad, self.options, offset_m)
            lead = self.helix_lead_s if self.helix_lead_of is None else self.helix_lead_of(mission)
            pad = lead + plan.begin_s   # begin_s < 0: the take-off runs before the helix
            if self.takeoff and pad > 0.0:
                longer = dataclasses.replace(self.options, spinup_s=self.options.spinup_s + pad)
                plan = build_plan(steps, pose.pos_w_m, pose.yaw_rad, longer, offset_m)
            return plan
        if mission is not None:
            return helix_only_plan(mission, helix_seq)
        return None

    def _start_mission(self, time_us: int, pose: VehiclePose) -> None:
        plan = self.mission_plan(pose, self.mission, self.nav_items, self.helix_seq, self.offset_m, self.rally_w_m)
        if plan is None:
            self.notes.append("mission start ignored: no mission")
            return
        self._launch_w = pose.pos_w_m
        self._fly(plan, FlightMode.MISSION, time_us, f"mission started at t_sim = {time_us / 1e6:.3f} s "
                                                     f"(plan t = {plan.begin_s:.3f} .. {plan.end_s:.3f} s)")

    # ------------------------------------------------------------------ per tick

    def reference(self, time_us: int, pose: VehiclePose | None = None) -> MissionSample | None:
        """The sample to fly at ``time_us``, or None when the controller must be idle.
        ``pose``: the measured pose (None: in the air at the origin, level)."""
        pose = pose or VehiclePose((0.0, 0.0, 0.0), 0.0, False)
        self._track_home(pose)
        if self._first_tick:
            self._first_tick = False
            if self.autostart and (self.mission is not None or self.nav_items):
                self.armed = True
                self._pending.append(FlightMode.MISSION)
        while self._pending:
            if self._pending[0] is FlightMode.MISSION and self.start_quantum_us and time_us % self.start_quantum_us:
                break  # held until the next whole quantum of sim time
            self._handle(self._pending.pop(0), time_us, pose)
        if not self.armed or self.plan is None or self.started_us is None:
            return None
        plan = self.plan
        t = self._plan_t(time_us)
        if self._next_wp < len(plan.waypoints) and t >= plan.waypoints[self._next_wp][0]:
            arrival, _, wp, radius = plan.waypoints[self._next_wp]
            off = self.offset_m
            d = sum((pose.pos_w_m[n] - off[n] - wp[n]) ** 2 for n in range(3)) ** 0.5
            if d <= (radius or self.acceptance_m):
                self._next_wp += 1
            else:  # not there yet: the clock waits at the arrival, where the reference rests
                self._paused_s += t - arrival
                t = arrival
        while self._next_reached < len(plan.reached) and t >= plan.reached[self._next_reached][0]:
            self.reached.append(plan.reached[self._next_reached][1])
            self._next_reached += 1
        if plan.touchdown_s is not None and t >= plan.touchdown_s - 1.0 and pose.on_ground:
            if self._ground_us is None:
                self._ground_us = time_us
            elif (time_us - self._ground_us) / 1e6 >= TOUCHDOWN_CONFIRM_S:
                self.reached.extend(q for _, q in plan.reached[self._next_reached:])
                self.notes.append(f"landed at t_sim = {time_us / 1e6:.3f} s: disarmed")
                self.armed, self.landed = False, True
                self._idle()
                return None
        else:
            self._ground_us = None
        if t >= plan.end_s and not self.done:
            self.done = True
            if plan.touchdown_s is None:
                self.notes.append(f"{self.mode.name.lower()} complete at plan t = {plan.end_s:g} s: holding")
                self.mode = FlightMode.HOLD
        return plan.sample(t)

    def _track_home(self, pose: VehiclePose) -> None:
        if (self.armed and not self._was_armed) or self.home_w_m is None:
            self.home_w_m = pose.pos_w_m
        self._was_armed = self.armed

    def planned_sample(self, time_us: int) -> MissionSample | None:
        """What the plan in force asks for at ``time_us``, without acting on it (no progress,
        no landing check): the reference between two exchanges, for reports; None when idle."""
        if not self.armed or self.plan is None or self.started_us is None:
            return None
        return self.plan.sample(self._plan_t(time_us))

    def mission_time_s(self, time_us: int) -> float:
        return 0.0 if self.plan is None or self.started_us is None else self._plan_t(time_us)
