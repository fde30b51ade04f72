"""One vehicle's exchange, sans I/O: what every runner calls once per lockstep exchange.

The SITL autopilot (autopilot/sitl_vehicle.py), the in-process paper runner and the in-process
flight runner (fleet/in_process.py, fleet/in_process_flight.py) are thin loops around this
class, so the three fly the same sequence and agree sample for sample:

  ``step(time_us, meas, on_ground, neighbours)``
      the flight manager's reference from the measured pose (None: idle, the controller is
      reset and the actuators are zero), the controller (outer BLF loop, eq. 25, attitude
      consensus, actuator trigger), envelope violations and actuator events counted, and the
      neighbour broadcast trigger (autopilot/control/broadcast_trigger.py): a ``NeighbourState``
      to publish, or None;
  ``step_raw(time_us, sensors, neighbours)``
      the raw feed: the navigator (autopilot/estimation/navigator.py) takes the exchange's raw
      sensors; until it has aligned the vehicle is idle (the flight manager is not ticked, so
      an autostart waits for it); then ``step`` on its pose and its land detector's ground
      contact. ``self.meas`` is the pose of the exchange either way (None before alignment);
  ``after(time_us, pos_w_m, battery_frac)``
      after the answer is on its way: the failsafes (autopilot/mission/failsafe.py) see the pose,
      home, the margins of this exchange and the battery; a mode they ask for is applied to the
      flight manager like a ground station's (flown from the next exchange). Returns their
      texts as (severity, text).

What comes in from the outside between exchanges (ground-link events, a lost neighbour) is
applied by the caller to ``cfg``, ``flight`` and ``failsafes`` before the next ``step``.
"""
from __future__ import annotations

from typing import Sequence

from autopilot.control.broadcast_trigger import BroadcastTriggerParams, broadcast_due
from autopilot.mission.failsafe import Failsafes
from autopilot.control.compiled_controller import CompiledController
from autopilot.control.vehicle_controller import (IDLE_OUTPUT, Measurement, NeighbourState, VehicleControllerConfig,
                                               VehicleControllerOutput)
from autopilot.mission.flight_manager import FlightManager, VehiclePose
from autopilot.ground.command_protocol import ModeRequested
from contracts.mission import MissionSample
from contracts.raw_sensors import VehicleSensors


class VehicleTick:
    """One vehicle's controller, flight manager, failsafes and broadcast trigger.

    ``publishes``: the vehicle has a fleet bus to publish on (a vehicle with no edges at all
    never publishes). The controller is the compiled one (autopilot/control/compiled_controller.py:
    one numba call per exchange, bit for bit the reference ``vehicle_step``).
    """

    def __init__(self, cfg: VehicleControllerConfig, flight: FlightManager, broadcast: BroadcastTriggerParams,
                 failsafes: Failsafes | None = None, publishes: bool = True, navigator=None) -> None:
        self.controller = CompiledController(cfg)
        self.navigator = navigator       # autopilot/estimation/navigator.py on the raw feed, else None
        self.meas: Measurement | None = None   # the pose of the last exchange
        self.flight = flight
        self.broadcast = broadcast
        self.failsafes = failsafes
        self.publishes = publishes
        self.sysid = cfg.instance + 1
        self.events = [0, 0, 0]          # actuator events per channel while flying
        self.violations = [0, 0, 0]      # exchanges with a margin <= 0 per axis while flying
        self.pub_seq = 0                 # neighbour messages published
        self._last_sent: tuple[float, float, float] | None = None
        self._since_sent = 0
        self.out: VehicleControllerOutput = IDLE_OUTPUT   # the last exchange's controller output
        self.ref: MissionSample | None = None             # the last exchange's reference (None: idle)
        flight.acceptance_m = cfg.params.nav_acceptance_m

    @property
    def cfg(self) -> VehicleControllerConfig:
        return self.controller.cfg

    @cfg.setter
    def cfg(self, cfg: VehicleControllerConfig) -> None:
        self.controller.cfg = cfg

    def step(self, time_us: int, meas: Measurement, on_ground: bool,
             neighbours: Sequence[NeighbourState | None]) -> NeighbourState | None:
        """One exchange (module docstring); returns the neighbour message to publish, or None.
        The controller output is ``self.out``, the reference ``self.ref``."""
        self.meas = meas
        flight = self.flight
        flight.offset_m = self.controller.cfg.offset_m  # plans are built without the controller's offset
        ref = flight.reference(time_us, VehiclePose(meas.pos_w_m, meas.euler_rad[2], on_ground))
        self.ref = ref
        if ref is None:  # idle: disarmed or not started; the next mission starts from scratch
            self.controller.reset()
            self.out = out = IDLE_OUTPUT
        else:
            self.out = out = self.controller.step(meas, ref, neighbours)
            fired, margin = out.fired, out.margin_frac
            for q in range(3):
                if fired[q]:
                    self.events[q] += 1
                if margin[q] <= 0.0:
                    self.violations[q] += 1
        self._since_sent += 1
        if ref is None or not self.publishes:
            return None
        e = out.att_error_rad
        if not broadcast_due(self.broadcast, self._last_sent, e, self._since_sent):
            return None
        self.pub_seq += 1
        self._last_sent = e
        self._since_sent = 0
        return NeighbourState(self.sysid, self.pub_seq, time_us, e, meas.euler_rad)

    def step_raw(self, time_us: int, sensors: VehicleSensors,
                 neighbours: Sequence[NeighbourState | None]) -> NeighbourState | None:
        """One exchange on the raw feed (module docstring)."""
        nav = self.navigator
        if not nav.update(sensors):
            self.meas = self.ref = None
            self.controller.reset()
            self.out = IDLE_OUTPUT
            self._since_sent += 1
            return None
        meas = nav.pose()
        armed = self.flight is None or self.flight.armed
        return self.step(time_us, meas, nav.on_ground(meas, armed), neighbours)

    def after(self, time_us: int, pos_w_m, battery_frac: float | None) -> list[tuple[int, str]]:
        """The failsafes after the exchange (module docstring); their texts (severity, text)."""
        fs = self.failsafes
        if fs is None:
            return []
        flight = self.flight
        flying = self.ref is not None
        nav = self.navigator
        position = nav.position_health(time_us) if nav is not None and nav.aligned else None
        decision = fs.step(time_us, flight.armed, flying, pos_w_m, flight.home_w_m,
                           self.out.margin_frac if flying else None, battery_frac, position)
        if decision.mode is not None:
            flight.apply(ModeRequested(decision.mode), time_us)
        return list(decision.texts)
