"""Build the fleet's plant, wind and sensor-noise models from a ``FleetConfig``.

Decision: the factory returns the three pieces (``make_fleet_plant``) and ``FleetSimulation``
bundles them for callers that want one object (the in-process runner, the lockstep server).
Random streams: two independent children of the passed generator (``rng.spawn(2)``): the
first drives the wind, the second the measurement noise. Turning noise on or off therefore
never changes the wind sequence (and vice versa); the same seed gives the same run.
"""
from __future__ import annotations

import numpy as np

from contracts.airframe import load_airframe
from contracts.config_error import ConfigError
from contracts.fleet_state import FleetState
from contracts.scenario import FleetConfig
from simulator.disturbances import MeasurementNoise, WindGust
from simulator.fleet_plant import FleetPlant
from simulator.paper_plant import PaperFleetPlant
from simulator.rigid_plant import RigidFleetPlant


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


class FleetSimulation:
    """Plant + wind + noise, stepped together. One ``step`` per tick:
    the wind is sampled (advancing its gust state) and held over the plant step."""

    def __init__(self, fleet: FleetConfig, rng: np.random.Generator) -> None:
        self.fleet = fleet
        self.plant, self.wind, self.noise = make_fleet_plant(fleet, rng)

    @property
    def time_us(self) -> int:
        return self.plant.time_us

    def step(self, actuators: np.ndarray, armed: np.ndarray | None = None) -> None:
        """Advance one dt with the actuator rows of the plant's ``actuator_mode``; ``armed``
        (N,) bool from the answers' mode flag (None = all armed)."""
        self.plant.step(actuators, self.wind.sample(), armed)  # type: ignore[call-arg]

    def true_state(self) -> FleetState:
        return self.plant.true_state()

    def measured_state(self) -> FleetState:
        """The true state plus one fresh draw of measurement noise: call once per tick
        (each call draws new noise)."""
        return self.noise.apply(self.plant.true_state())
