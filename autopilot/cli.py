"""hexa-autopilot: one vehicle's autopilot process (MAVLink system id = instance + 1).

    hexa-autopilot --instance I --scenario SCENARIO.yaml [--sim-host H] [--base-port P]
                   [--router tcp/127.0.0.1:7447] [--bus-mode peer|client] [--bus-listen ENDPOINT]
                   [--record OUT.npz] [--strategy S] [--set NAME=V] [--sched batch|normal]

Joins the Zenoh fleet bus (client: all data through the router; peer: direct links to the other
vehicles, listening on --bus-listen, default an ephemeral loopback port, tcp/127.0.0.1:0) and
waits until every in-neighbour's liveliness token is on it (at most --connect-timeout), then
connects to the simulator's TCP base_port + I (retrying for --connect-timeout), checks that the
simulator's plant matches the scenario (rotor vs channel actuators, physics step), waits for
tick 0 (at most --connect-timeout: the simulator starts once every vehicle is connected), and
runs one controller tick per lockstep state until the simulator ends the run. Bus first: when
tick 0 comes, every vehicle's links from its in-neighbours are up, so no first message is lost.
Exit codes: 0 the simulator ended the run; 1 a fault (link lost, a
neighbour's message missing, no router); 2 a user error (bad file, key or value); 130 interrupted.

--sched batch (the default) puts the process and every thread it starts (zenoh's included) under
Linux SCHED_BATCH: a woken autopilot then does not pre-empt the running simulator. The simulator
wakes every autopilot in turn each tick; under SCHED_OTHER the first woken autopilot takes the
simulator's core in the middle of that burst (seen with py-spy: 17 % of the simulator's wall
time inside send). Measured in bench/README.md; ``normal`` keeps the default policy.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

from contracts.cli_main import ArgumentParser, run_main
from contracts.config_error import ConfigError

DEFAULT_PEER_LISTEN = "tcp/127.0.0.1:0"  # peer mode without --bus-listen: an ephemeral loopback port


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="hexa-autopilot", description="One vehicle's autopilot process.",
                       epilog="exit codes: 0 the simulator ended the run, 1 a fault, 2 a user error, "
                              "130 interrupted (docs/cli.md)")
    p.add_argument("--instance", type=int, required=True, help="vehicle index i (MAVLink system id i+1)")
    p.add_argument("--scenario", required=True, help="scenario YAML (fleet, graph, controller, mission)")
    p.add_argument("--sim-host", help="lockstep server address (default: the scenario's sitl.sim_host)")
    p.add_argument("--base-port", type=int, help="lockstep base port; this vehicle uses BASE_PORT + i")
    p.add_argument("--router", action="append", help="Zenoh router endpoint (repeatable; default: the scenario's)")
    p.add_argument("--bus-mode", choices=("peer", "client"),
                   help="fleet-bus session mode (default: the scenario's sitl.bus_mode)")
    p.add_argument("--bus-listen", action="append", metavar="ENDPOINT",
                   help="peer mode: own listen endpoint (repeatable; default tcp/127.0.0.1:0)")
    p.add_argument("--strategy", choices=("fixed", "switching", "relative"), help="actuator trigger strategy")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="parameter override")
    p.add_argument("--record", help="write this vehicle's per-tick record (.npz) here at the end")
    p.add_argument("--sched", choices=("batch", "normal"), default="batch",
                   help="CPU scheduling policy of this process (default batch: never pre-empts the simulator)")
    p.add_argument("--connect-timeout", type=float, default=30.0,
                   help="wall seconds for each start-up step: the in-neighbours on the bus, reaching the "
                        "simulator, its tick 0")
    p.add_argument("--neighbour-timeout", type=float, default=5.0,
                   help="wall seconds to wait for a neighbour's announced message")
    g = p.add_argument_group("MAVLink ground link (autopilot/GROUND_LINK.md)")
    g.add_argument("--ground", action="store_true",
                   help="serve the ground link; the vehicle then waits for a ground station to arm and start")
    g.add_argument("--autostart", action="store_true",
                   help="with --ground: still fly the scenario's mission from the first tick")
    g.add_argument("--ground-host", default="127.0.0.1",
                   help="address the ground-link sockets bind to and send their telemetry to")
    g.add_argument("--gcs-port", type=int, default=18570, help="GCS link socket base (vehicle i binds BASE + i)")
    g.add_argument("--gcs-remote-port", type=int, default=14550, help="where the GCS link sends")
    g.add_argument("--api-port", type=int, default=14580, help="API link socket base (vehicle i binds BASE + i)")
    g.add_argument("--api-remote-port", type=int, default=14540, help="API link sends to BASE + i")
    g.add_argument("--home-lat", type=float, default=47.397742, help="home latitude [deg] (GLOBAL_POSITION_INT)")
    g.add_argument("--home-lon", type=float, default=8.545594, help="home longitude [deg]")
    g.add_argument("--home-alt", type=float, default=488.0, help="home altitude AMSL [m]")
    g.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing: FILE holds the passphrase (key = its SHA-256, as MAVProxy); "
                        "default: the scenario's sitl.signing_key_file, else unsigned")
    return p


def set_batch_scheduling() -> None:
    """SCHED_BATCH for every thread of this process and the threads they start later (Linux; a
    no-op elsewhere): a process forked from the fork server may already hold threads a library
    re-created after the fork. Lowering one's own policy needs no privilege."""
    if hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_BATCH"):
        try:
            tids = [int(t) for t in os.listdir("/proc/self/task")]
        except OSError:
            tids = [0]
        for tid in tids:
            try:
                os.sched_setscheduler(tid, os.SCHED_BATCH, os.sched_param(0))
            except (ProcessLookupError, PermissionError):
                pass  # a thread that ended meanwhile


def wait_for_neighbours(bus, timeout_s: float, poll_s: float = 0.005) -> list[int]:
    """Wait (wall-clock bounded) until every in-neighbour's liveliness token is on the bus;
    returns the sysids still missing after ``timeout_s`` (empty: all present)."""
    deadline = time.monotonic() + timeout_s
    while True:
        missing = sorted(set(bus.in_neighbours) - bus.alive_neighbours())
        if not missing or time.monotonic() >= deadline:
            return missing
        time.sleep(poll_s)


def run(argv: list[str] | None) -> int:
    a = _parser().parse_args(argv)
    if a.sched == "batch":
        set_batch_scheduling()  # before numpy's and zenoh's threads exist: they inherit it
    from contracts.mission_file import load_mission
    from autopilot.sitl_vehicle import VehicleRunError, run_vehicle
    from autopilot.vehicle_record import VehicleRecorder
    from autopilot.vehicle_setup import (broadcast_params, build_vehicle, flight_timing, plan_options,
                                        scenario_graph, talks_on_bus)
    from autopilot.params.vehicle_params import parse_overrides
    from autopilot.lockstep_client import LinkClosed, LockstepClient, LockstepClientError
    from contracts.scenario import load_scenario

    scenario = load_scenario(a.scenario)
    mission = load_mission(scenario.mission_path)
    graph = scenario_graph(scenario)
    cfg = build_vehicle(scenario, mission, a.instance, a.strategy, parse_overrides(a.set), graph)
    sysid = a.instance + 1
    sitl = scenario.sitl
    host = a.sim_host or sitl.sim_host
    base_port = a.base_port if a.base_port is not None else sitl.base_port
    routers = a.router or [sitl.router_endpoint]
    bus_mode = a.bus_mode or sitl.bus_mode
    if a.bus_listen and bus_mode != "peer":
        raise ConfigError("--bus-listen: needs bus mode 'peer' (a client only connects to the router)")
    bus_listen = (a.bus_listen or [DEFAULT_PEER_LISTEN]) if bus_mode == "peer" else []
    expected_mode = "channel" if scenario.mode == "decoupled" else "rotor"
    dt_us = round(scenario.fleet.dt_s * 1e6)
    recorder = VehicleRecorder(sysid, keep=bool(a.record), exchange_steps=cfg.exchange_steps, dt_us=dt_us)
    tag = f"hexa-autopilot {sysid}"
    client = LockstepClient(a.instance, host, base_port, connect_timeout_s=a.connect_timeout,
                            recv_timeout_s=max(10.0, a.neighbour_timeout + 5.0))
    bus = None
    link = None
    flight = None
    failsafes = None
    if a.ground:
        from autopilot.mission.failsafe import Failsafes
        from autopilot.params.vehicle_params import param_table, with_param
        from autopilot.mission.flight_manager import FlightManager
        from autopilot.mission.flight_plan import FlightPlanError
        from autopilot.ground.param_protocol import ParamEntry
        from autopilot.ground.telemetry import GpsModel
        from autopilot.ground.link import GroundLink, GroundLinkConfig

        noise = scenario.fleet.noise

        view = {"params": cfg.params}

        def entries():
            return [ParamEntry(n, v, m.min, m.max) for n, v, m in param_table(view["params"])]

        def setter(name: str, value: float) -> str | None:
            try:
                view["params"] = with_param(view["params"], name, value)
            except ConfigError as err:
                return str(err)
            return None

        envelope_check = None
        if scenario.mode == "cascade":  # the decoupled paper loop has no attitude loop to outrun
            from autopilot.control.envelope_feasibility import envelope_problem

            checked = [None, None, None]   # mission, params, reason: both immutable, nothing else counts
            est_err = (0.0, 0.0, 0.0)
            if scenario.fleet.sensors.raw:   # the truth's error adds the estimator's
                from autopilot.control.envelope_feasibility import estimation_error_bound_m
                from autopilot.vehicle_setup import estimator_params
                from contracts.airframe import load_airframe
                ep = estimator_params(scenario.fleet.sensors, load_airframe(scenario.controller.airframe))
                est_err = estimation_error_bound_m(ep.gps_pos_noise_min_m, ep.baro_noise_m)

            def envelope_check(m):
                p = view["params"]
                if checked[0] is not m or checked[1] is not p:
                    checked[:] = m, p, envelope_problem(m, p, p.rates.outer_divisor * scenario.fleet.dt_s, est_err)
                return checked[2]

        key_file = a.signing_key or sitl.signing_key_file
        signing_key = None
        if key_file:
            from contracts.ground.signing import read_key_file
            signing_key = read_key_file(key_file)
        ground_contact = scenario.fleet.plant.kind == "rigid"
        try:
            link = GroundLink(GroundLinkConfig(a.instance, a.ground_host, a.gcs_port, a.gcs_remote_port, a.api_port,
                                               a.api_remote_port, a.home_lat, a.home_lon, a.home_alt,
                                               ground_contact=ground_contact, signing_key=signing_key,
                                               gps=GpsModel(noise.position_std_m, noise.velocity_std_mps,
                                                            noise.enabled)),
                              entries, setter, envelope_check,
                              link_loss_s=lambda: view["params"].value("COM_DL_LOSS_T"))
        except OSError as err:
            raise ConfigError(err.strerror or str(err)) from None
        from autopilot.mission.nav_plan import GeoHome

        fc = scenario.flight
        extra = {} if fc is None else {"options": plan_options(fc), "takeoff": fc.takeoff, "land": fc.land,
                                       # every vehicle pads to the fleet's lead for the uploaded mission
                                       "helix_lead_of": lambda m: flight_timing(scenario, m).helix_lead_s}
        flight = FlightManager(mission if a.autostart else None, autostart=a.autostart, offset_m=cfg.offset_m,
                               home=GeoHome(a.home_lat, a.home_lon, a.home_alt), start_quantum_us=1_000_000,
                               **extra)
        if not a.autostart:
            cfg = dataclasses.replace(cfg, mission=mission)  # replaced by the uploaded plan

        def plan_check(pose, plan, nav, helix_seq, rally):
            """The flight plan a mission start would fly (FlightPlanError if none can be flown)."""
            offset = flight.offset_m
            if plan is not None:   # an uploaded helix plan brings this vehicle's offset with it
                if plan.offsets_m and a.instance >= len(plan.offsets_m):
                    raise FlightPlanError(f"the plan's offsets list {len(plan.offsets_m)} vehicles, "
                                          f"none for instance {a.instance}")
                offset = plan.offset(a.instance)
            flight.mission_plan(pose, plan, nav, helix_seq, offset, rally)

        link.plan_check = plan_check
        failsafes = Failsafes(cfg.params.failsafe, can_land=ground_contact)
        if signing_key is not None:
            print(f"{tag}: ground link signed (MAVLink 2 signing, key from {key_file})", file=sys.stderr, flush=True)
        link.start()
    elif scenario.flight is not None:  # hexa-fleet run of a whole flight: as the in-process runner flies it
        from autopilot.mission.failsafe import Failsafes
        from autopilot.mission.flight_manager import FlightManager

        fc = scenario.flight
        timing = flight_timing(scenario, mission)
        flight = FlightManager(mission, autostart=True, options=timing.options, takeoff=fc.takeoff, land=fc.land,
                               offset_m=cfg.offset_m, helix_lead_s=timing.helix_lead_s)
        failsafes = Failsafes(cfg.params.failsafe)
    try:
        # the bus first: the simulator's tick 0 comes once every vehicle is connected, so by then
        # each vehicle's links from its in-neighbours are up and no first message is missed
        fleet_size = scenario.fleet.n_vehicles
        talks = talks_on_bus(graph, a.instance)
        if talks:
            from autopilot.bus.fleet_bus import BusError, FleetBus
            try:
                bus = FleetBus(sitl.fleet_name, sysid, [m + 1 for m in cfg.in_neighbours], routers, bus_listen,
                               mode=bus_mode)
            except BusError as err:
                print(f"{tag}: {err}", file=sys.stderr)
                return 1
            missing = wait_for_neighbours(bus, a.connect_timeout)
            if missing:
                print(f"{tag}: fleet bus: in-neighbour(s) sysid {', '.join(map(str, missing))} not on the bus "
                      f"within {a.connect_timeout} s (no liveliness token): not connecting to the simulator",
                      file=sys.stderr)
                return 1
        try:
            ann = client.connect()
        except LockstepClientError as err:
            print(f"{tag}: {err}", file=sys.stderr)
            return 1
        if ann.actuator_mode != expected_mode:
            raise ConfigError(f"the simulator on {host}:{base_port + a.instance} runs {ann.actuator_mode} actuators; "
                              f"scenario mode {scenario.mode!r} needs {expected_mode} (plant.kind "
                              f"{'paper' if expected_mode == 'channel' else 'rigid'}): refusing to fly")
        if ann.dt_us != dt_us:
            raise ConfigError(f"the simulator's step is {ann.dt_us} us, the scenario's {dt_us} us: refusing to fly")
        if ann.exchange_steps != cfg.exchange_steps:
            raise ConfigError(f"the simulator exchanges every {ann.exchange_us} us, the scenario's exchange_dt_s is "
                              f"{cfg.exchange_steps * dt_us} us: refusing to fly")
        if ann.n_vehicles != scenario.fleet.n_vehicles:
            raise ConfigError(f"the simulator runs {ann.n_vehicles} vehicles, the scenario {scenario.fleet.n_vehicles}")
        if ann.sensor_feed != scenario.fleet.sensors.feed:
            raise ConfigError(f"the simulator sends the {ann.sensor_feed} sensor feed, the scenario's sensors.feed is "
                              f"{scenario.fleet.sensors.feed}: refusing to fly")
        # tick 0 comes once the whole fleet is connected (and the simulator has compiled its
        # kernels): a slow start is waited for as long as connecting, not one receive's bound
        if not client.wait_readable(a.connect_timeout):
            print(f"{tag}: no tick 0 from the simulator within {a.connect_timeout} s of connecting",
                  file=sys.stderr)
            return 1
        print(f"{tag}: flying ({scenario.mode}, {ann.actuator_mode} actuators, in-neighbours "
              f"{[m + 1 for m in cfg.in_neighbours]}, bus {bus_mode if bus else 'off'})", file=sys.stderr, flush=True)
        navigator = None
        if scenario.fleet.sensors.raw:   # the vehicle flies on its own estimate
            from autopilot.vehicle_setup import build_navigator
            from contracts.geodesy import GeoHome
            navigator = build_navigator(scenario, a.instance, flight.home if flight is not None else GeoHome())
        try:
            ticks = run_vehicle(client, bus, cfg, graph, mission, broadcast_params(scenario), fleet_size,
                                recorder, a.neighbour_timeout, link=link, flight=flight, failsafes=failsafes,
                                navigator=navigator)
        except LinkClosed:
            ticks = recorder.ticks
            print(f"{tag}: the simulator ended the run after {ticks} ticks "
                  f"(published {recorder.bus_published}, received {recorder.bus_received} neighbour messages)",
                  file=sys.stderr, flush=True)
            return 0
        except (LockstepClientError, VehicleRunError) as err:
            print(f"{tag}: {err}", file=sys.stderr)
            return 1
        return 0
    finally:
        if a.record:
            recorder.save(a.record, flight, failsafes)
        if link is not None:
            link.stop()
        if bus is not None:
            bus.close()
        client.close()


def main(argv: list[str] | None = None) -> int:
    """Exit codes: contracts/cli_main.py (SIGTERM stops like Ctrl-C: the record is written)."""
    return run_main("hexa-autopilot", run, argv)


if __name__ == "__main__":
    sys.exit(main())
