"""Arming, flight mode and mission progress of one vehicle, on sim time (pure).

The ground link (wall time, its own thread) turns MAVLink into events; the lockstep loop hands
them to ``FlightManager.apply`` once per tick, then asks ``reference`` what to fly. Rules:
  * disarmed: the controller is idle (actuators zero: rotors stopped, channel inputs zero) and its
    state is reset, so every mission starts from the controller's initial state;
  * armed, not started (READY): idle as well, motors at their minimum speed in rotor mode;
  * MISSION (MISSION_START, or DO_SET_MODE AUTO.MISSION): mission time t = 0 at the tick the
    start is applied; the helix is flown for its duration, then MISSION_ITEM_REACHED for the
    helix item and the mode becomes HOLD: the reference freezes at the helix end (zero
    derivatives) with the envelope margins frozen at their end values;
  * a new plan replaces the mission only while not flying one (the ground link answers DENIED
    to uploads meanwhile); disarming in flight needs force (the command machine asks for it).
``autostart`` (used by ``hexa-fleet run``) arms and starts the mission at the first tick, which
is what the in-process runner does.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from autopilot.core.mission import Mission, MissionSample, mission_time_s
from autopilot.ground.command_protocol import ArmRequested, MissionStartRequested, ModeRequested
from autopilot.ground.modes import FlightMode


@dataclass
class FlightManager:
    mission: Mission | None
    autostart: bool = False
    helix_seq: int = 0
    armed: bool = False
    mode: FlightMode = FlightMode.READY
    started_us: int | None = None
    done: bool = False
    notes: list[str] = field(default_factory=list)   # one-line reports for STATUSTEXT / the log
    reached: list[int] = field(default_factory=list)  # MISSION_ITEM_REACHED seqs to announce
    _frozen: MissionSample | None = None
    _first_tick: bool = True

    @property
    def flying_mission(self) -> bool:
        return self.mode is FlightMode.MISSION and self.started_us is not None and not self.done

    def set_plan(self, mission: Mission | None, helix_seq: int = 0) -> None:
        if self.flying_mission:
            self.notes.append("plan change ignored while flying a mission")
            return
        self.mission = mission
        self.helix_seq = helix_seq

    def apply(self, event: object, time_us: int) -> None:
        if isinstance(event, ArmRequested):
            self.armed = event.arm
            if not event.arm:
                self.mode, self.started_us, self.done, self._frozen = FlightMode.READY, None, False, None
            self.notes.append("armed" if event.arm else "disarmed")
        elif isinstance(event, MissionStartRequested) or (
                isinstance(event, ModeRequested) and event.mode is FlightMode.MISSION):
            self._start(time_us)
        elif isinstance(event, ModeRequested):
            if event.mode is FlightMode.HOLD and self.started_us is not None:
                self._freeze(time_us)
            self.mode = event.mode
            self.notes.append(f"mode {event.mode.name}")

    def _start(self, time_us: int) -> None:
        if self.mission is None:
            self.notes.append("mission start ignored: no mission")
            return
        if not self.armed:
            self.armed = True  # MISSION_START on a disarmed vehicle is refused by the command machine
        self.mode, self.started_us, self.done, self._frozen = FlightMode.MISSION, time_us, False, None
        self.notes.append(f"mission started at t_sim = {time_us / 1e6:.3f} s")

    def _freeze(self, time_us: int) -> None:
        t = mission_time_s(time_us, self.started_us)
        if self.mission is not None:
            t = min(t, self.mission.helix.duration_s)
            s = self.mission.sample(t)
            self._frozen = MissionSample(s.t_s, s.pos_m, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), s.yaw_rad,
                                         tuple((m[0], m[1], 0.0, 0.0) for m in s.margins))

    def reference(self, time_us: int) -> MissionSample | None:
        """The sample to fly at ``time_us``, or None when the controller must be idle."""
        if self._first_tick:
            self._first_tick = False
            if self.autostart:
                self.armed = True
                self._start(time_us)
        if not self.armed or self.started_us is None or self.mission is None:
            return None
        if self._frozen is not None:
            return self._frozen
        t = mission_time_s(time_us, self.started_us)
        if t >= self.mission.helix.duration_s and not self.done:
            self.done = True
            self.reached.append(self.helix_seq)
            self.mode = FlightMode.HOLD
            self.notes.append(f"helix complete after {self.mission.helix.duration_s:g} s: holding")
            self._freeze(time_us)
            return self._frozen
        return self.mission.sample(t)

    def mission_time_s(self, time_us: int) -> float:
        return 0.0 if self.started_us is None else mission_time_s(time_us, self.started_us)
