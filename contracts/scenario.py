"""Scenario files: the fleet (plant, airframe, spawns, graph, disturbances, noise, seed)
and the mission they fly. The same file drives ``hexa-sim``, the in-process runner and the
SITL launcher.

Every key is checked: an unknown key, a wrong type or a non-physical value raises
``ConfigError`` naming the file, the key and the reason.

Schema (units in the key names; frames: world z up, docs/controller.md §1.1)::

    name: paper-decoupled
    mission: ../plans/paper_helix.yaml   # path relative to the scenario file
    mode: decoupled                 # decoupled | cascade   (docs/controller.md §12)
    duration_s: 30.0                # mission time flown; default: the helix duration
    dt_s: 0.001                     # physics step
    exchange_dt_s: 0.001            # lockstep exchange period: a whole multiple of dt_s, default dt_s;
                                    # the autopilot's fastest loop (every loop period must be a
                                    # whole multiple of it; the flight preset's attitude loop: 0.002)
    seed: 1                         # seeds every numpy.random.Generator of the run
    plant:
      kind: paper                   # paper (decoupled channels, eqs. 6/24) | rigid (eq. 1)
      airframe: paper               # built-in airframe name or a YAML path
      paper_disturbances: true      # g_n1, g_n2, f_iq1 of docs/controller.md §1.3 (paper plant only)
      z_disturbance_scale: 0.1      # docs/controller.md §15 item 9: scale of g_32
    wind: {mean_w_mps: [0, 0, 0], gust_std_mps: 0.0, gust_time_constant_s: 2.0}
    noise: {position_std_m: 0.0, velocity_std_mps: 0.0, angle_std_rad: 0.0, rate_std_rps: 0.0}
                                    # (the state feed's noise; the raw feed's are the sensor models)
    sensors: {feed: state}          # state | raw (HIL_SENSOR / HIL_GPS; rigid plant only) and the
                                    # sensor models (contracts/sensor_models.py, contracts/LOCKSTEP.md)
    graph:
      leader_gains: [1, 0, 0, 0]
      adjacency: [[0,0,0,0], [1,0,0,0], [0,1,0,0], [1,0,1,0]]   # row i: from whom i receives
    controller: {preset: paper, strategy: relative, overrides: {}}
                                    # and airframe: the model the autopilot assumes (mixer);
                                    # default plant.airframe (set it apart for a mismatch study)
    broadcast: {mode: every_tick, lam: 0.1, mu: 0.001, max_silence_ticks: 0}  # neighbour bus trigger
    sitl:                           # where the SITL processes meet (defaults: one host, loopback)
      sim_host: 127.0.0.1           # lockstep server address (vehicle i on base_port + i)
      base_port: 4560
      router_endpoint: tcp/127.0.0.1:7447   # Zenoh router the autopilots connect to
      fleet_name: hexafleet         # Zenoh key namespace hexafleet/<fleet_name>/<sysid>/...
      bus_mode: client              # peer: autopilots exchange over direct links (each listens;
                                    # the router only introduces them) | client: all data through
                                    # the router (across machines, through routers elsewhere)
      signing_key_file: fleet.key   # optional: MAVLink 2 signing for every vehicle's ground link;
                                    # the file holds a passphrase (key = its SHA-256, as MAVProxy);
                                    # relative to this file (autopilot/GROUND_LINK.md "Signing")
    vehicles:
      - {position_m: [0.1, 0.4, 0.0], euler_rad: [0.1, 0.2, 0.2]}
      - {position_m: [2.0, 0.4, 0.0], battery: {capacity_mah: 300, initial_soc: 0.6}}
                                    # battery (optional, rigid plant only): this vehicle's pack
                                    # capacity (default: the airframe's) and charge at t = 0
                                    # (default 1); contracts/battery_pack.py
    flight:                         # optional: fly a whole flight (autopilot/mission/flight_plan*.py)
      takeoff: true                 # vehicles resting on the ground take off to the helix entry
      land: true                    # after the helix: exit to rest, descend, touch down, disarm
      transit_margin_m: 0.5         # transit envelope k_a = k_b outside the helix (> 0)
      cruise_mps: 1.0               # transit speed; climb_mps, descent_mps, touchdown_mps,
      accel_mps2: 0.5               # accel_mps2, entry_s, spinup_s likewise (PlanOptions)
      settle_s: 10.0                # the run ends when every vehicle has landed and disarmed,
                                    # or settle_s after the longest plan's end
  Without ``flight`` the run starts at mission time t = 0 on the helix. With it,
  vehicles spawned at z = 0 rest on the ground; mission time t = 0 is the helix start (the
  take-off runs at t < 0) and the report's helix figures cover 0 <= t < duration only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contracts.battery_pack import BatteryOverride, parse_battery_override
from contracts.config_error import ConfigError
from contracts.config_values import check_keys as _check_keys
from contracts.suggest import did_you_mean
from contracts.config_values import load_yaml_mapping
from contracts.config_values import number as _num
from contracts.config_values import vec3 as _vec3
from contracts.sensor_models import SensorConfig, parse_sensors


@dataclass(frozen=True)
class Spawn:
    """Initial pose of one vehicle in W; at rest (zero velocity and rates)."""

    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    euler_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class WindConfig:
    """Constant wind plus first-order (Gauss-Markov) gusts, in W."""

    mean_w_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std_mps: float = 0.0
    gust_time_constant_s: float = 2.0


@dataclass(frozen=True)
class NoiseConfig:
    """White Gaussian measurement noise added to the state sent to the autopilot."""

    position_std_m: float = 0.0
    velocity_std_mps: float = 0.0
    angle_std_rad: float = 0.0
    rate_std_rps: float = 0.0

    @property
    def enabled(self) -> bool:
        return any(v > 0.0 for v in (self.position_std_m, self.velocity_std_mps,
                                     self.angle_std_rad, self.rate_std_rps))


@dataclass(frozen=True)
class PlantConfig:
    kind: str = "rigid"  # "paper" | "rigid"
    airframe: str = "hexa_2kg"
    paper_disturbances: bool = True
    z_disturbance_scale: float = 0.1


@dataclass(frozen=True)
class FleetConfig:
    """Everything the simulator needs to build the fleet's plant."""

    plant: PlantConfig
    spawns: tuple[Spawn, ...]
    dt_s: float = 0.001
    seed: int = 1
    wind: WindConfig = field(default_factory=WindConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    #: physics steps per lockstep exchange (K = exchange_dt_s / dt_s): the simulator and the
    #: autopilots exchange state and commands once per K steps; the plant integrates K steps in
    #: between with the answered command held; noise is drawn once per exchange
    exchange_steps: int = 1
    #: the scenario's ``vehicles[i].battery``, one per spawn; empty (e.g. hexa-sim --vehicles): every
    #: vehicle flies the airframe's pack, full
    batteries: tuple[BatteryOverride, ...] = ()
    #: the scenario's ``sensors:``: which feed the autopilots fly on (state or raw) and the raw
    #: feed's sensor models
    sensors: SensorConfig = field(default_factory=SensorConfig)

    @property
    def exchange_dt_s(self) -> float:
        return self.exchange_steps * self.dt_s

    @property
    def n_vehicles(self) -> int:
        return len(self.spawns)

    @property
    def actuator_mode(self) -> str:
        return "channel" if self.plant.kind == "paper" else "rotor"


@dataclass(frozen=True)
class GraphConfig:
    leader_gains: tuple[float, ...]
    adjacency: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class ControllerConfig:
    preset: str = "paper"
    strategy: str = "relative"
    overrides: tuple[tuple[str, Any], ...] = ()
    #: the vehicle model the autopilot assumes (its mixer's rotor table), a built-in airframe name
    #: or a YAML path; defaults to the plant's airframe. The plant's airframe is the truth: set
    #: this to another file and the controller flies a model that differs from the vehicle.
    airframe: str = "hexa_2kg"


@dataclass(frozen=True)
class BroadcastConfig:
    """Neighbour-broadcast trigger (autopilot.control.broadcast_trigger)."""

    mode: str = "every_tick"
    lam: float = 0.1
    mu: float = 1e-3
    max_silence_ticks: int = 0


@dataclass(frozen=True)
class SitlConfig:
    sim_host: str = "127.0.0.1"
    base_port: int = 4560
    router_endpoint: str = "tcp/127.0.0.1:7447"
    fleet_name: str = "hexafleet"
    bus_mode: str = "client"  # fleet-bus session mode: "peer" | "client" (autopilot/bus/fleet_bus.py)
    signing_key_file: str | None = None  # passphrase file of the ground links' signing key (absolute)


@dataclass(frozen=True)
class Scenario:
    path: str
    name: str
    mode: str
    mission_path: str
    duration_s: float | None
    fleet: FleetConfig
    graph: GraphConfig
    controller: ControllerConfig
    broadcast: BroadcastConfig = field(default_factory=BroadcastConfig)
    sitl: SitlConfig = field(default_factory=SitlConfig)
    flight: "FlightConfig | None" = None


@dataclass(frozen=True)
class FlightConfig:
    """The scenario's ``flight`` section (schema above); speeds [m/s], times [s], margin [m]."""

    takeoff: bool = True
    land: bool = True
    transit_margin_m: float = 0.5
    cruise_mps: float = 1.0
    climb_mps: float = 0.5
    descent_mps: float = 0.5
    touchdown_mps: float = 0.2
    accel_mps2: float = 0.5
    entry_s: float = 4.0
    spinup_s: float = 1.0
    settle_s: float = 10.0


def _flight(f: str, d: Any) -> FlightConfig | None:
    if d is None:
        return None
    keys = {k for k in FlightConfig.__dataclass_fields__}
    _check_keys(f"{f}: flight", d, keys)
    vals: dict[str, Any] = {}
    for k in ("takeoff", "land"):
        if k in d:
            if not isinstance(d[k], bool):
                raise ConfigError(f"{f}: flight.{k}: expected true or false, got {d[k]!r}")
            vals[k] = d[k]
    for k in keys - {"takeoff", "land"}:
        if k in d:
            vals[k] = _num(f"{f}: flight.{k}", d[k], nonneg=k in ("spinup_s", "settle_s"),
                           positive=k not in ("spinup_s", "settle_s"))
    return FlightConfig(**vals)


_TOP_KEYS = {"name", "mission", "mode", "duration_s", "dt_s", "exchange_dt_s", "seed", "plant", "wind", "noise",
             "flight", "graph", "controller", "vehicles", "broadcast", "sitl", "sensors"}


def _airframe(f: str, key: str, value: Any) -> str:
    """An airframe name, or a YAML path made absolute against the scenario file's folder."""
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{f}: {key}: expected an airframe name or a YAML path, got {value!r}")
    if value.endswith((".yaml", ".yml")) and not Path(value).is_absolute():
        return str((Path(f).parent / value).resolve())
    return value


def parse_scenario(data: dict, path: str = "<scenario>") -> Scenario:
    f = path
    _check_keys(f, data, _TOP_KEYS)
    for req in ("mission", "vehicles", "graph"):
        if req not in data:
            raise ConfigError(f"{f}: missing key '{req}'")
    mode = data.get("mode", "decoupled")
    if mode not in ("decoupled", "cascade"):
        raise ConfigError(f"{f}: mode: expected 'decoupled' or 'cascade', got {mode!r}"
                          f"{did_you_mean(str(mode), ('decoupled', 'cascade'))}")
    dt_s = _num(f"{f}: dt_s", data.get("dt_s", 0.001), positive=True)
    if dt_s > 0.02:
        raise ConfigError(f"{f}: dt_s: {dt_s} s is too coarse for the 1 kHz controller (max 0.02)")
    seed = data.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{f}: seed: expected a non-negative integer, got {seed!r}")
    duration = data.get("duration_s")
    if duration is not None:
        duration = _num(f"{f}: duration_s", duration, positive=True)

    p = _check_keys(f"{f}: plant", data.get("plant", {}),
                    {"kind", "airframe", "paper_disturbances", "z_disturbance_scale"})
    kind = p.get("kind", "rigid")
    if kind not in ("paper", "rigid"):
        raise ConfigError(f"{f}: plant.kind: expected 'paper' or 'rigid', got {kind!r}"
                          f"{did_you_mean(str(kind), ('paper', 'rigid'))}")
    airframe = _airframe(f, "plant.airframe", p.get("airframe", "paper" if kind == "paper" else "hexa_2kg"))
    pd = p.get("paper_disturbances", True)
    if not isinstance(pd, bool):
        raise ConfigError(f"{f}: plant.paper_disturbances: expected true or false, got {pd!r}")
    plant = PlantConfig(kind=kind, airframe=airframe, paper_disturbances=pd,
                        z_disturbance_scale=_num(f"{f}: plant.z_disturbance_scale",
                                                 p.get("z_disturbance_scale", 0.1), nonneg=True))
    if mode == "decoupled" and kind != "paper":
        raise ConfigError(f"{f}: mode 'decoupled' needs plant.kind 'paper' (the channel models of eqs. 6 and 24)")

    w = _check_keys(f"{f}: wind", data.get("wind", {}), {"mean_w_mps", "gust_std_mps", "gust_time_constant_s"})
    wind = WindConfig(mean_w_mps=_vec3(f"{f}: wind.mean_w_mps", w.get("mean_w_mps", [0, 0, 0])),
                      gust_std_mps=_num(f"{f}: wind.gust_std_mps", w.get("gust_std_mps", 0.0), nonneg=True),
                      gust_time_constant_s=_num(f"{f}: wind.gust_time_constant_s",
                                                w.get("gust_time_constant_s", 2.0), positive=True))
    n = _check_keys(f"{f}: noise", data.get("noise", {}),
                    {"position_std_m", "velocity_std_mps", "angle_std_rad", "rate_std_rps"})
    noise = NoiseConfig(**{k: _num(f"{f}: noise.{k}", v, nonneg=True) for k, v in n.items()})
    sensors = parse_sensors(f"{f}: sensors", data.get("sensors"))
    if sensors.raw and kind != "rigid":
        raise ConfigError(f"{f}: sensors.feed: the raw feed needs plant.kind 'rigid' (the {kind} plant has no "
                          "rigid-body physics for an IMU to measure)")
    if sensors.raw and noise.enabled:
        raise ConfigError(f"{f}: noise: applies to the state feed only; the raw feed's noise is the sensor "
                          "models' (sensors.gyro, .accel, .mag, .baro, .gps)")

    vehicles = data["vehicles"]
    if not isinstance(vehicles, list) or not vehicles:
        raise ConfigError(f"{f}: vehicles: expected a non-empty list of spawn poses")
    spawns = []
    batteries = []
    for k, v in enumerate(vehicles):
        _check_keys(f"{f}: vehicles[{k}]", v, {"position_m", "euler_rad", "battery"})
        if v.get("battery") is not None and kind == "paper":
            raise ConfigError(f"{f}: vehicles[{k}].battery: the paper plant has no battery (no rotor speeds to "
                              "draw power); plant.kind rigid takes its pack from the airframe")
        batteries.append(parse_battery_override(f"{f}: vehicles[{k}].battery", v["battery"])
                         if v.get("battery") is not None else BatteryOverride())
        e = _vec3(f"{f}: vehicles[{k}].euler_rad", v.get("euler_rad", [0, 0, 0]))
        if abs(e[0]) >= math.pi / 2 or abs(e[1]) >= math.pi / 2:
            raise ConfigError(f"{f}: vehicles[{k}].euler_rad: |roll| and |pitch| must be < pi/2 (Assumption 1 of the paper, docs/controller.md §1.1)")
        spawns.append(Spawn(position_m=_vec3(f"{f}: vehicles[{k}].position_m", v.get("position_m", [0, 0, 0])),
                            euler_rad=e))
    nv = len(spawns)

    g = _check_keys(f"{f}: graph", data["graph"], {"leader_gains", "adjacency"})
    lg = g.get("leader_gains")
    adj = g.get("adjacency")
    if not isinstance(lg, list) or len(lg) != nv:
        raise ConfigError(f"{f}: graph.leader_gains: expected {nv} numbers (one per vehicle), got {lg!r}")
    if not isinstance(adj, list) or len(adj) != nv or any(not isinstance(r, list) or len(r) != nv for r in adj):
        raise ConfigError(f"{f}: graph.adjacency: expected a {nv}x{nv} matrix (row i: from whom vehicle i receives)")
    graph = GraphConfig(
        leader_gains=tuple(_num(f"{f}: graph.leader_gains[{i}]", x, nonneg=True) for i, x in enumerate(lg)),
        adjacency=tuple(tuple(_num(f"{f}: graph.adjacency[{i}][{j}]", x, nonneg=True) for j, x in enumerate(r))
                        for i, r in enumerate(adj)))

    c = _check_keys(f"{f}: controller", data.get("controller", {}), {"preset", "strategy", "overrides", "airframe"})
    strategy = c.get("strategy", "relative")
    if strategy not in ("fixed", "switching", "relative"):
        raise ConfigError(f"{f}: controller.strategy: expected fixed, switching or relative, got {strategy!r}"
                          f"{did_you_mean(str(strategy), ('fixed', 'switching', 'relative'))}")
    ov = c.get("overrides", {}) or {}
    if not isinstance(ov, dict):
        raise ConfigError(f"{f}: controller.overrides: expected a mapping of parameter name to value")
    controller = ControllerConfig(preset=str(c.get("preset", "paper")), strategy=strategy,
                                  overrides=tuple(sorted(ov.items())),
                                  airframe=_airframe(f, "controller.airframe", c.get("airframe", airframe)))

    b = _check_keys(f"{f}: broadcast", data.get("broadcast", {}), {"mode", "lam", "mu", "max_silence_ticks"})
    bmode = b.get("mode", "every_tick")
    if bmode not in ("every_tick", "relative"):
        raise ConfigError(f"{f}: broadcast.mode: expected every_tick or relative, got {bmode!r}"
                          f"{did_you_mean(str(bmode), ('every_tick', 'relative'))}")
    lam = _num(f"{f}: broadcast.lam", b.get("lam", 0.1), nonneg=True)
    if lam >= 1.0:
        raise ConfigError(f"{f}: broadcast.lam: must be in [0, 1), got {lam}")
    silence = b.get("max_silence_ticks", 0)
    if isinstance(silence, bool) or not isinstance(silence, int) or silence < 0:
        raise ConfigError(f"{f}: broadcast.max_silence_ticks: expected a non-negative integer, got {silence!r}")
    broadcast = BroadcastConfig(bmode, lam, _num(f"{f}: broadcast.mu", b.get("mu", 1e-3), positive=True), silence)
    si = _check_keys(f"{f}: sitl", data.get("sitl", {}), {"sim_host", "base_port", "router_endpoint",
                                                                "fleet_name", "bus_mode", "signing_key_file"})
    port = si.get("base_port", 4560)
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535 - nv:
        raise ConfigError(f"{f}: sitl.base_port: expected a TCP port with room for {nv} vehicles, got {port!r}")
    for key in ("sim_host", "router_endpoint", "fleet_name"):
        if key in si and (not isinstance(si[key], str) or not si[key]):
            raise ConfigError(f"{f}: sitl.{key}: expected a non-empty string")
    fleet_name = si.get("fleet_name", "hexafleet")
    if not fleet_name.replace("_", "").replace("-", "").isalnum():
        raise ConfigError(f"{f}: sitl.fleet_name: use letters, digits, '-' and '_' only (a Zenoh key chunk)")
    bus_mode = si.get("bus_mode", "client")
    if bus_mode not in ("peer", "client"):
        raise ConfigError(f"{f}: sitl.bus_mode: expected 'peer' or 'client', got {bus_mode!r}"
                          f"{did_you_mean(str(bus_mode), ('peer', 'client'))}")
    key_file = si.get("signing_key_file")
    if key_file is not None:
        if not isinstance(key_file, str) or not key_file:
            raise ConfigError(f"{f}: sitl.signing_key_file: expected a path to a passphrase file")
        key_file = key_file if Path(key_file).is_absolute() else str((Path(path).parent / key_file).resolve())
    sitl = SitlConfig(si.get("sim_host", "127.0.0.1"), port, si.get("router_endpoint", "tcp/127.0.0.1:7447"),
                      fleet_name, bus_mode, key_file)

    mission = data["mission"]
    if not isinstance(mission, str):
        raise ConfigError(f"{f}: mission: expected a path to a mission YAML file")
    mission_path = mission if Path(mission).is_absolute() else str((Path(path).parent / mission).resolve())

    exchange = _num(f"{f}: exchange_dt_s", data.get("exchange_dt_s", dt_s), positive=True)
    steps = round(exchange / dt_s)
    if steps < 1 or abs(steps * dt_s - exchange) > 1e-9 * max(1.0, exchange):
        raise ConfigError(f"{f}: exchange_dt_s: {exchange} s is not a whole multiple of dt_s ({dt_s} s)")
    if exchange > 0.1:
        raise ConfigError(f"{f}: exchange_dt_s: {exchange} s is slower than any loop of the controller (max 0.1 s)")
    fleet = FleetConfig(plant=plant, spawns=tuple(spawns), dt_s=dt_s, seed=seed, wind=wind, noise=noise,
                        exchange_steps=steps, batteries=tuple(batteries), sensors=sensors)
    if data.get("flight") is not None and kind != "rigid":
        raise ConfigError(f"{f}: flight: take-off and landing need plant.kind 'rigid' (the paper plant has no ground)")
    return Scenario(path=path, name=str(data.get("name", Path(path).stem)), mode=mode,
                    mission_path=mission_path, duration_s=duration, fleet=fleet, graph=graph,
                    controller=controller, broadcast=broadcast, sitl=sitl, flight=_flight(f, data.get("flight")))


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    return parse_scenario(load_yaml_mapping(path), str(path))
