"""Build the fleet's plant, wind and sensor-noise models from a ``FleetConfig``.

Decision: the factory returns the three pieces (``make_fleet_plant``) and ``FleetSimulation``
bundles them for callers that want one object (the in-process runner, the lockstep server).
Random streams: two independent children of the passed generator (``rng.spawn(2)``): the
first drives the wind, the second the measurement noise. Turning noise on or off therefore
never changes the wind sequence (and vice versa); the same seed gives the same run.

Raw sensors (``sensors.feed: raw``; simulator/sensors.py): a third child of the generator,
spawned after those two (so it leaves them unchanged), drives the sensor models; with the state
feed there is no sensor suite and no third child.

Battery (simulator/battery.py): the rigid plant's vehicles carry the airframe's pack (with the
scenario's per-vehicle overrides), drawn once per physics step from the rotor speeds at the
step's start, right before the plant's step; the paper plant, or an airframe without
``battery:``, has none (``battery`` is None). It uses no random stream.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from contracts.airframe import load_airframe
from contracts.battery_pack import BatteryOverride
from contracts.config_error import ConfigError
from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome
from contracts.scenario import FleetConfig
from simulator.battery import FleetBattery
from simulator.disturbances import MeasurementNoise, WindGust
from simulator.fleet_exchange import RigidExchange
from simulator.fleet_plant import FleetPlant
from simulator.paper_plant import PaperFleetPlant
from simulator.rigid_plant import RigidFleetPlant
from simulator.sensors import SensorSuite


def make_fleet_plant(fleet: FleetConfig, rng: np.random.Generator
                     ) -> tuple[FleetPlant, WindGust, MeasurementNoise]:
    """Plant for ``fleet.plant.kind`` ("paper" | "rigid"), its wind and its noise model."""
    airframe = load_airframe(fleet.plant.airframe)
    kind = fleet.plant.kind
    plant: FleetPlant
    if kind == "paper":
        plant = PaperFleetPlant(airframe, fleet.spawns, fleet.dt_s,
                                paper_disturbances=fleet.plant.paper_disturbances,
                                z_disturbance_scale=fleet.plant.z_disturbance_scale)
    elif kind == "rigid":
        plant = RigidFleetPlant(airframe, fleet.spawns, fleet.dt_s)
    else:
        raise ConfigError(f"plant.kind: expected 'paper' or 'rigid', got {kind!r}")
    wind_rng, noise_rng = rng.spawn(2)
    wind = WindGust(fleet.wind, fleet.n_vehicles, fleet.dt_s, wind_rng)
    noise = MeasurementNoise(fleet.noise, noise_rng)
    return plant, wind, noise


def make_fleet_battery(fleet: FleetConfig, plant: FleetPlant) -> FleetBattery | None:
    """The fleet's packs (module docstring), or None when its plant has no battery."""
    airframe = getattr(plant, "airframe", None)
    pack = airframe.battery if airframe is not None and fleet.plant.kind == "rigid" else None
    if pack is None:
        for k, b in enumerate(fleet.batteries):
            if b != BatteryOverride():
                raise ConfigError(f"vehicles[{k}].battery: the {fleet.plant.kind} plant of airframe "
                                  f"'{fleet.plant.airframe}' has no battery (the airframe has no battery: section)")
        return None
    return FleetBattery(pack, airframe.drag_torque_constant_nm_per_radps2, fleet.n_vehicles, fleet.dt_s,
                        fleet.batteries)


def make_sensor_suite(fleet: FleetConfig, plant: FleetPlant, rng: np.random.Generator,
                      home: GeoHome = GeoHome()) -> SensorSuite | None:
    """The raw feed's sensors (module docstring), sampled once per exchange; None with the
    state feed. ``rng``: the generator ``make_fleet_plant`` spawned its two children from."""
    if not fleet.sensors.raw:
        return None
    (sensor_rng,) = rng.spawn(1)
    return SensorSuite(fleet.sensors, fleet.n_vehicles, fleet.exchange_dt_s, plant.airframe.gravity_mps2, home,
                       sensor_rng)


class FleetSimulation:
    """Plant + wind + noise + battery (+ the raw feed's sensors), stepped together. One ``step`` per physics step: the
    battery draws the step (rotor speeds at its start), the wind is sampled (advancing its gust
    state) and held over the plant step; ``step_exchange``: the physics steps of one lockstep
    exchange at once."""

    def __init__(self, fleet: FleetConfig, rng: np.random.Generator) -> None:
        self.fleet = fleet
        self.plant, self.wind, self.noise = make_fleet_plant(fleet, rng)
        self.sensors = make_sensor_suite(fleet, self.plant, rng)
        self.battery = make_fleet_battery(fleet, self.plant)
        self._rotor_speeds = self.plant.rotor_speeds_view_radps() if self.battery is not None else None
        self._exchange = (RigidExchange(self.plant, self.wind, self.battery)
                          if isinstance(self.plant, RigidFleetPlant) else None)

    @property
    def time_us(self) -> int:
        return self.plant.time_us

    def step(self, actuators: np.ndarray, armed: np.ndarray | None = None) -> None:
        """Advance one dt with the actuator rows of the plant's ``actuator_mode``; ``armed``
        (N,) bool from the answers' mode flag (None = all armed)."""
        if self.battery is not None:
            self.battery.step(self._rotor_speeds, armed)
        self.plant.step(actuators, self.wind.sample(), armed)  # type: ignore[call-arg]

    def step_exchange(self, actuators: np.ndarray, armed: np.ndarray | None = None, n_steps: int = 1,
                      stop: Callable[[int, FleetState], bool] | None = None) -> int:
        """``n_steps`` calls of ``step`` with the same actuators and ``armed``, bit for bit; the
        rigid plant's in one compiled call (simulator/fleet_exchange.py). ``stop(j, truth)``, if
        given, sees the true state before each later step j = 1 .. n_steps-1 (a run's per-step
        record); when it returns True the fleet is left just before step j (a diverged run ends
        there). Returns the steps taken."""
        if self._exchange is not None:
            return self._exchange.run(actuators, armed, n_steps, stop)
        for j in range(n_steps):
            if j and stop is not None and stop(j, self.plant.true_state()):
                return j
            self.step(actuators, armed)
        return n_steps

    def true_state(self) -> FleetState:
        return self.plant.true_state()

    def measured_state(self) -> FleetState:
        """The true state plus one fresh draw of measurement noise: call once per tick
        (each call draws new noise)."""
        return self.noise.apply(self.plant.true_state())
