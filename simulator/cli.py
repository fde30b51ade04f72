"""hexa-sim: the lockstep fleet simulator (contract: contracts/LOCKSTEP.md).

    hexa-sim --scenario missions/scenarios/paper_scenario.yaml [--duration 30]
    hexa-sim --vehicles 4 --airframe hexa_2kg --plant rigid --dt 0.001 --seed 1 \\
             --spawn 0,0,0 --spawn 1,0,0,0,0,1.57 ...

Exit codes: 0 done (duration reached), 1 a vehicle fault or startup timeout (one line),
2 a user error (bad file, key, value or busy port; one line), 130 interrupted.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

from contracts.battery_state import BATTERY_STATUS_PERIOD_US
from contracts.cli_main import ArgumentParser, run_main
from contracts.config_error import ConfigError
from contracts.lockstep_codec import ned_wire_values
from contracts.scenario import FleetConfig, PlantConfig, Spawn, load_scenario
from simulator.bundle_encoder import BundleEncoder
from simulator.lockstep_server import LockstepError, LockstepServer, ServerConfig
from simulator.plant_factory import FleetSimulation


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="hexa-sim", description="Lockstep six-rotor fleet simulator (MAVLink HIL over TCP).",
                       formatter_class=_Formatter,
                       epilog="examples:\n"
                              "  .venv/bin/hexa-sim --scenario missions/scenarios/paper_scenario.yaml --duration 30\n"
                              "  .venv/bin/hexa-sim --vehicles 2 --spawn 0,0,0 --spawn 2,0,0 --speed 1\n"
                              "exit codes: 0 done, 1 a vehicle fault or start-up timeout, 2 a user error, "
                              "130 interrupted (docs/cli.md)")
    p.add_argument("--scenario", help="scenario YAML (its fleet section is used)")
    p.add_argument("--vehicles", type=int, help="number of vehicles (without --scenario)")
    p.add_argument("--airframe", default="hexa_2kg", help="built-in airframe name or YAML path")
    p.add_argument("--plant", choices=("rigid", "paper"), default="rigid",
                   help="rigid: rigid-body six-rotor model, rotor commands; "
                        "paper: the paper's decoupled channels, channel commands")
    p.add_argument("--dt", type=float, default=0.001, help="physics step [s]")
    p.add_argument("--exchange-dt", type=float,
                   help="lockstep exchange period, a whole multiple of --dt [s] (default: --dt)")
    p.add_argument("--seed", type=int, default=1, help="random seed of the wind and the measurement noise")
    p.add_argument("--spawn", action="append", default=[],
                   help="x,y,z[,roll,pitch,yaw] in W (x north, y west, z up) [m, rad]; repeat once per vehicle "
                        "(default: 2 m apart on x)")
    p.add_argument("--speed", type=float, help="pace sim time to SPEED x wall time (default: as fast as possible)")
    p.add_argument("--host", default="127.0.0.1", help="address the lockstep server listens on")
    p.add_argument("--base-port", type=int, default=4560, help="vehicle i listens on BASE_PORT + i")
    p.add_argument("--duration", type=float, help="sim seconds to run (default: the scenario's, else forever)")
    p.add_argument("--silent-timeout", type=float, default=5.0, help="wall seconds before a silent vehicle is a fault")
    p.add_argument("--on-silent", choices=("exit", "drop"), default="exit",
                   help="on a vehicle fault: exit non-zero, or drop it and hold its last command")
    p.add_argument("--connect-timeout", type=float, default=60.0,
                   help="wall seconds for all vehicles to connect (and each to answer tick 0)")
    p.add_argument("--forever", action="store_true", help="run until stopped, ignoring the scenario's duration")
    p.add_argument("--until-landed", action="store_true",
                   help="also end after the first exchange in which every vehicle, having flown, answers disarmed "
                        "(a whole flight: take-off, mission, landing)")
    p.add_argument("--record", help="write the run record (true states and actuators per tick, .npz) here on exit")
    return p


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults stated after each help (a help that already says its default is left alone);
    the epilog's example lines kept as written."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default in (None, False, [], argparse.SUPPRESS):
            return text
        return super()._get_help_string(action)


class RunRecorder:
    """Per-physics-step truth and actuators of a run, written as .npz (the SITL report's plant side).

    Arrays: exchange_steps (physics steps per exchange), time_us (T,), pos_w_m (T, N, 3) and
    euler_rad (T, N, 3), vel_w_mps (T, N, 3) true state in W (before measurement noise) at every physics step t_k,
    actuators (T, N, 6) as applied over [t_k, t_k+1) (the answers of the exchange that step
    belongs to). At the end of the run: final_pos_w_m, final_vel_w_mps (N, 3), final_on_ground (N,)
    of the plant's state after the last exchange, and with a battery battery_consumed_mah,
    battery_soc, battery_min_voltage_v (N,)."""

    def __init__(self, exchange_steps: int = 1) -> None:
        self.exchange_steps = exchange_steps
        self.time_us: list[int] = []
        self.rows: list[np.ndarray] = []
        self.actuators: list[np.ndarray] = []

    def __call__(self, tick: int, truth, actuators: np.ndarray) -> None:
        self.time_us.append(truth.time_us)
        self.rows.append(np.concatenate([truth.pos_w_m, truth.euler_rad, truth.vel_w_mps], axis=1))
        self.actuators.append(actuators)

    def save(self, path: str, final_state=None, battery=None) -> None:
        rows = np.stack(self.rows) if self.rows else np.zeros((0, 0, 9))
        end = {} if final_state is None else {"final_pos_w_m": final_state.pos_w_m, "final_vel_w_mps": final_state.vel_w_mps,
                                              "final_on_ground": final_state.on_ground}
        if battery is not None:
            end.update(battery_consumed_mah=battery.consumed_mah, battery_soc=battery.soc,
                       battery_min_voltage_v=battery.min_voltage_v)
        tmp = f"{path}.tmp.npz"
        np.savez(tmp, exchange_steps=self.exchange_steps, time_us=np.array(self.time_us, dtype=np.int64),
                 pos_w_m=rows[:, :, 0:3],
                 euler_rad=rows[:, :, 3:6],
                 vel_w_mps=rows[:, :, 6:9],
                 actuators=np.stack(self.actuators) if self.actuators else np.zeros((0, 0, 6)), **end)
        os.replace(tmp, path)


def _spawn(text: str) -> Spawn:
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        raise ConfigError(f"--spawn {text!r}: expected x,y,z[,roll,pitch,yaw] numbers") from None
    if len(v) not in (3, 6) or not all(math.isfinite(x) for x in v):
        raise ConfigError(f"--spawn {text!r}: expected 3 or 6 finite numbers")
    e = tuple(v[3:]) if len(v) == 6 else (0.0, 0.0, 0.0)
    if abs(e[0]) >= math.pi / 2 or abs(e[1]) >= math.pi / 2:
        raise ConfigError(f"--spawn {text!r}: |roll| and |pitch| must be < pi/2")
    return Spawn(position_m=tuple(v[:3]), euler_rad=e)  # type: ignore[arg-type]


def _positive(name: str, v: float | None) -> None:
    if v is not None and not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name}: expected a positive number, got {v}")


def _fleet(a: argparse.Namespace) -> tuple[FleetConfig, float | None]:
    if a.scenario:
        if a.vehicles is not None or a.spawn:
            raise ConfigError("--scenario: give either a scenario file or --vehicles/--spawn, not both")
        sc = load_scenario(a.scenario)
        if a.exchange_dt is not None:
            raise ConfigError("--exchange-dt: the scenario's exchange_dt_s sets it")
        return sc.fleet, sc.duration_s
    if a.vehicles is None:
        raise ConfigError("hexa-sim: give --scenario FILE or --vehicles N")
    if a.vehicles < 1:
        raise ConfigError(f"--vehicles: expected >= 1, got {a.vehicles}")
    _positive("--dt", a.dt)
    if a.seed < 0:
        raise ConfigError(f"--seed: expected a non-negative integer, got {a.seed}")
    if a.spawn and len(a.spawn) != a.vehicles:
        raise ConfigError(f"--spawn: given {len(a.spawn)} times for --vehicles {a.vehicles}")
    spawns = tuple(_spawn(s) for s in a.spawn) if a.spawn else \
        tuple(Spawn(position_m=(2.0 * i, 0.0, 0.0)) for i in range(a.vehicles))  # 2 m apart on x
    steps = 1
    if a.exchange_dt is not None:
        _positive("--exchange-dt", a.exchange_dt)
        steps = round(a.exchange_dt / a.dt)
        if steps < 1 or abs(steps * a.dt - a.exchange_dt) > 1e-9 * max(1.0, a.exchange_dt):
            raise ConfigError(f"--exchange-dt {a.exchange_dt}: not a whole multiple of --dt {a.dt}")
    return FleetConfig(plant=PlantConfig(kind=a.plant, airframe=a.airframe), spawns=spawns,
                       dt_s=a.dt, seed=a.seed, exchange_steps=steps), None


def run(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    fleet, scenario_duration = _fleet(a)
    for name, v in (("--speed", a.speed), ("--duration", a.duration), ("--silent-timeout", a.silent_timeout),
                    ("--connect-timeout", a.connect_timeout)):
        _positive(name, v)
    if not 0 < a.base_port <= 65535 - fleet.n_vehicles + 1:
        raise ConfigError(f"--base-port: {a.base_port} + {fleet.n_vehicles} vehicles is outside 1..65535")
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    cfg = ServerConfig(host=a.host, base_port=a.base_port, connect_timeout_s=a.connect_timeout,
                       silent_timeout_s=a.silent_timeout, on_fault=a.on_silent, speed=a.speed,
                       duration_s=None if a.forever else (a.duration if a.duration is not None else scenario_duration),
                       exchange_steps=fleet.exchange_steps, until_landed=a.until_landed)
    recorder = RunRecorder(fleet.exchange_steps) if a.record else None
    server = LockstepServer(sim.plant, cfg, measure=sim.noise.apply if fleet.noise.enabled else None,
                            advance_exchange=sim.step_exchange, record=recorder, battery=sim.battery,
                            sensors=sim.sensors)
    server.listen()
    ports = server.ports
    print(f"hexa-sim: ready: {fleet.n_vehicles} vehicles, plant {fleet.plant.kind} ({sim.plant.actuator_mode} "
          f"actuators), dt {round(fleet.dt_s * 1e6)} us, exchange every {fleet.exchange_steps} step(s), "
          f"listening on {a.host} ports {ports[0]}..{ports[-1]}, {_battery_line(sim)}, "
          f"{fleet.sensors.feed} sensor feed",
          file=sys.stderr, flush=True)
    _warm_up(fleet)   # while the autopilots connect: a cold cache compiles now, not after tick 0
    try:
        summary = server.run()
    finally:
        if recorder is not None:
            recorder.save(a.record, sim.plant.true_state(), sim.battery)
    print(summary.line(), file=sys.stderr, flush=True)
    return 0


def _warm_up(fleet: FleetConfig) -> None:
    """Compile, or load from numba's cache, every kernel of an exchange (noise, bundle encoding,
    battery, plant step) on a scratch copy of the fleet, so that the first exchange pays none."""
    scratch = FleetSimulation(fleet, np.random.default_rng(0))
    state = scratch.noise.apply(scratch.true_state())
    BundleEncoder(fleet.n_vehicles).encode(state, ned_wire_values(state))
    scratch.step_exchange(np.zeros((fleet.n_vehicles, 6)), np.ones(fleet.n_vehicles, dtype=bool), fleet.exchange_steps)


def _battery_line(sim: FleetSimulation) -> str:
    b = sim.battery
    if b is None:
        return "no battery"
    p = b.pack
    return (f"battery {p.cells}S {p.capacity_mah:g} mAh (BATTERY_STATUS every "
            f"{BATTERY_STATUS_PERIOD_US // 1000} ms of sim time)")


def main(argv: list[str] | None = None) -> int:
    """Exit codes (contracts/cli_main.py): 0 done, 1 a vehicle fault or start-up timeout (LockstepError),
    2 a user error (ConfigError, or an OSError such as a busy port), 130 interrupted (Ctrl-C, SIGTERM:
    the record and sockets are closed first)."""
    return run_main("hexa-sim", run, argv, failures=(LockstepError,), user_errors=(OSError,))


if __name__ == "__main__":
    sys.exit(main())
