"""Build one vehicle's controller configuration from a scenario (start-up, not per tick).

Used alike by the autopilot process and by the in-process runner, so that both fly exactly
the same controller: the graph is validated (spanning tree from the leader), the parameter
preset is loaded for this instance with the scenario's overrides and strategy, and in cascade
mode the mixer is built from the rotor table of the airframe the autopilot reads itself
(``controller.airframe``, by default the plant's: the autopilot's model of the vehicle, as PX4's
airframe config, which may differ from the simulator's truth on purpose).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.broadcast_trigger import BroadcastTriggerParams
from autopilot.mission.flight_plan_build import PlanOptions, build_plan, hexafleet_steps
from autopilot.control.graph import CommunicationGraph
from autopilot.control.mixer import Mixer, build_mixer
from autopilot.params.vehicle_params import load_params
from autopilot.control.trigger import STRATEGIES
from autopilot.control.vehicle_controller import VehicleControllerConfig
from autopilot.estimation.estimator_params import EstimatorParams
from contracts.airframe import Airframe, load_airframe
from contracts.config_error import ConfigError
from contracts.mission import Mission
from contracts.scenario import FlightConfig, Scenario
from contracts.sensor_models import SensorConfig


def airframe_mixer(af: Airframe) -> Mixer:
    """The controller's mixer from the airframe's rotor table (docs/controller.md §10.1)."""
    return build_mixer([math.radians(r.azimuth_deg) for r in af.rotors], [r.arm_m for r in af.rotors],
                       [float(r.spin) for r in af.rotors], af.lift_constant_n_per_radps2,
                       af.drag_torque_constant_nm_per_radps2, af.rotor_speed_min_radps,
                       af.rotor_speed_max_radps)


def scenario_graph(scenario: Scenario) -> CommunicationGraph:
    return CommunicationGraph.from_config(scenario.graph.adjacency, scenario.graph.leader_gains,
                                          where=f"{scenario.path}: graph")


def broadcast_params(scenario: Scenario) -> BroadcastTriggerParams:
    b = scenario.broadcast
    return BroadcastTriggerParams(mode=b.mode, lam=b.lam, mu=b.mu, max_silence_ticks=b.max_silence_ticks)


def plan_options(fc: FlightConfig) -> PlanOptions:
    """The flight-plan options of the scenario's ``flight`` section."""
    return PlanOptions(cruise_mps=fc.cruise_mps, climb_mps=fc.climb_mps, descent_mps=fc.descent_mps,
                       touchdown_mps=fc.touchdown_mps, accel_mps2=fc.accel_mps2, transit_margin_m=fc.transit_margin_m,
                       entry_s=fc.entry_s, spinup_s=fc.spinup_s)


def build_vehicle(scenario: Scenario, mission: Mission, instance: int, strategy: str | None = None,
                  overrides: dict[str, float] | None = None,
                  graph: CommunicationGraph | None = None) -> VehicleControllerConfig:
    """Validated controller configuration of vehicle ``instance`` (0-based)."""
    fleet = scenario.fleet
    n = fleet.n_vehicles
    if not 0 <= instance < n:
        raise ConfigError(f"{scenario.path}: --instance {instance}: the fleet has vehicles 0..{n - 1}")
    graph = graph or scenario_graph(scenario)
    if mission.offsets_m and len(mission.offsets_m) < n:
        raise ConfigError(f"{scenario.mission_path}: offsets_m lists {len(mission.offsets_m)} vehicles, "
                          f"the fleet has {n}")
    strategy = strategy or scenario.controller.strategy
    ov = dict(scenario.controller.overrides)
    ov["TRIG_STRATEGY"] = float(STRATEGIES.index(strategy))
    ov.update(overrides or {})
    params = load_params(scenario.controller.preset, instance, ov)
    if params.rates.outer_divisor * fleet.dt_s > 0.1:
        raise ConfigError(f"{scenario.path}: outer loop period {params.rates.outer_divisor * fleet.dt_s} s "
                          f"is too slow (max 0.1 s)")
    k = fleet.exchange_steps
    if params.rates.inner_divisor % k or params.rates.outer_divisor % k:
        raise ConfigError(f"{scenario.path}: exchange_dt_s {fleet.exchange_dt_s:g} s ({k} physics steps): vehicle "
                          f"sysid {instance + 1}'s loops (RATE_INNER_DIV {params.rates.inner_divisor}, RATE_OUTER_DIV "
                          f"{params.rates.outer_divisor}) must run every whole multiple of it")
    mixer = airframe_mixer(load_airframe(scenario.controller.airframe)) if scenario.mode == "cascade" else None
    nbrs = graph.in_neighbours(instance)
    return VehicleControllerConfig(instance=instance, mode=scenario.mode, params=params, mission=mission,
                                   leader_gain=graph.leader_gains[instance], in_neighbours=nbrs,
                                   weights=tuple(graph.adjacency[instance][m] for m in nbrs),
                                   dt_s=fleet.dt_s, mixer=mixer, exchange_steps=k)


def estimator_params(sensors: SensorConfig, airframe: Airframe) -> EstimatorParams:
    """The onboard estimator's parameters on the raw feed: its own defaults (the IMU's datasheet
    noise, PX4's gates and delays; autopilot/estimation/estimator_params.py), gravity from the
    airframe the autopilot reads, and the earth field at home from the scenario's magnetometer
    model — what PX4 looks up in its world magnetic model for the vehicle's position — and the
    GPS noise floors of an RTK receiver (EKF2_GPS_P_NOISE 0.02 m, EKF2_GPS_V_NOISE 0.05 m/s, as
    PX4's RTK set-up lowers them from 0.5 m and 0.3 m/s: with those floors the filter trusts a
    2 cm fix like a 50 cm one and its position wanders by decimetres), and an accelerometer-bias
    process noise ten times the sensor's random walk (EKF2_ACC_B_NOISE: ekf2's process noises
    sit above the datasheet's; at the sensor's own value the filter grows overconfident in its
    tilt while the vehicle rests — tilt and accelerometer bias are not separable at rest — and
    a take-off after a few seconds on the ground had its GPS fixes rejected and diverged)."""
    return EstimatorParams(gravity_mps2=airframe.gravity_mps2, earth_field_ned_gauss=sensors.mag.field_ned_gauss,
                           gps_pos_noise_min_m=RTK_GPS_POS_NOISE_MIN_M, gps_vel_noise_min_mps=RTK_GPS_VEL_NOISE_MIN_MPS,
                           accel_bias_random_walk_mps3_rthz=ACCEL_BIAS_PROCESS_NOISE_MPS3_RTHZ)


def build_navigator(scenario: Scenario, instance: int, home):
    """Vehicle ``instance``'s navigator on the raw feed (autopilot/estimation/navigator.py), with
    ``estimator_params``; a vehicle spawned above the ground is refused in one line: the
    navigator aligns at rest on the ground."""
    from autopilot.estimation.navigator import Navigator

    fleet = scenario.fleet
    z = fleet.spawns[instance].position_m[2]
    if z > 0.0:
        raise ConfigError(f"{scenario.path}: sensors.feed raw: vehicles[{instance}] spawns {z:g} m up; the raw feed's "
                          f"estimator aligns at rest on the ground (spawn every vehicle at z = 0, or fly the state feed)")
    return Navigator(estimator_params(fleet.sensors, load_airframe(scenario.controller.airframe)), home,
                     fleet.exchange_dt_s)


#: EKF2_GPS_P_NOISE, EKF2_GPS_V_NOISE for an RTK receiver (``estimator_params``)
RTK_GPS_POS_NOISE_MIN_M = 0.02
RTK_GPS_VEL_NOISE_MIN_MPS = 0.05
#: EKF2_ACC_B_NOISE of the raw feed's estimator (``estimator_params``)
ACCEL_BIAS_PROCESS_NOISE_MPS3_RTHZ = 0.06


def talks_on_bus(graph: CommunicationGraph, instance: int) -> bool:
    """The vehicle has a fleet-bus edge (an in- or out-neighbour): only such a vehicle opens a
    bus and publishes its state."""
    n = len(graph.adjacency)
    return any(graph.adjacency[instance][m] > 0 for m in range(n)) or \
        any(graph.adjacency[j][instance] > 0 for j in range(n))


#: the helix lead of a whole flight beyond its longest take-off from the spawn poses [s]: room for
#: what the vehicles measure at rest (a take-off planned from a pose 1 cm lower climbs 20 ms longer)
HELIX_LEAD_MARGIN_S = 0.25


@dataclass(frozen=True)
class FlightTiming:
    """The shared timing of a scenario's whole flight (its ``flight`` section), the same in every
    process: ``options`` the plan options, ``helix_lead_s`` the time from the mission start
    (the first tick) to the helix start — every vehicle that takes off pads its spin-up hold to
    it (``FlightManager.helix_lead_s``), so the fleet enters the helix on one tick; ``begin_s``
    the mission time of the first tick (t = 0 at the helix start); ``span_s`` the longest plan
    from the first tick [s]; ``start_delay_s`` the sim time from the first tick to the mission
    start (``estimator_start_delay_s``). Computed from the scenario's spawn poses, which every autopilot
    knows; each vehicle plans from its measured pose, within ``HELIX_LEAD_MARGIN_S``."""

    options: PlanOptions
    helix_lead_s: float
    begin_s: float
    span_s: float
    start_delay_s: float = 0.0


def estimator_start_delay_s(scenario: Scenario) -> float:
    """Sim time from the first tick to an autostarted mission's start [s]: 0 on the state feed;
    on the raw feed the navigator aligns on the first GPS fix (autopilot/estimation/navigator.py),
    measured at t = 0 and delivered at the first exchange at or after the receiver's delay
    (simulator/sensors.py), and the mission starts there."""
    fleet = scenario.fleet
    if not fleet.sensors.raw:
        return 0.0
    xchg_us = int(round(fleet.exchange_dt_s * 1e6))
    delay_us = int(round(fleet.sensors.gps.delay_s * 1e6))
    return -(-delay_us // xchg_us) * xchg_us / 1e6


def flight_timing(scenario: Scenario, mission: Mission) -> FlightTiming:
    fc = scenario.flight
    if fc is None:
        raise ConfigError(f"{scenario.path}: no 'flight' section (a whole flight needs one)")
    base = plan_options(fc)
    steps = hexafleet_steps(mission, 0, fc.takeoff, fc.land)
    ground = [i for i, sp in enumerate(scenario.fleet.spawns) if sp.position_m[2] <= 0.0]  # these take off
    plans = {i: build_plan(steps, scenario.fleet.spawns[i].position_m, scenario.fleet.spawns[i].euler_rad[2], base,
                           mission.offset(i)) for i in ground}
    lead = (max(-p.begin_s for p in plans.values()) + HELIX_LEAD_MARGIN_S) if fc.takeoff and plans else 0.0
    delay = estimator_start_delay_s(scenario)
    span = max([lead + p.end_s for p in plans.values()] + [mission.helix.duration_s]) + delay
    return FlightTiming(base, lead, -lead - delay, span, delay)
