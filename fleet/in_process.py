"""The in-process runner: the simulator package's plant and every vehicle's exchange in one
loop, no sockets — the same ``VehicleTick`` (autopilot/vehicle_tick.py) each SITL autopilot
calls, so the two ways to run agree sample for sample (tests/sitl/test_sitl_equivalence.py).

It applies exactly the SITL's rules:
  * the controller sees the state the wire would deliver: the measured state (noise model)
    rounded to float32 (``lockstep_codec.quantise_state``), and the plant receives the
    actuator values rounded to float32 (``quantise_actuators``);
  * neighbour data published at tick k is used from tick k+1 (``NeighbourState``);
  * a vehicle with a bus edge publishes while it flies, when its broadcast trigger fires (every
    tick by default);
  * the battery (rigid plant): the packs are drawn at every physics step from the rotor speeds,
    the armed flag held over the exchange (a disarmed vehicle draws its avionics only), and each
    exchange has every vehicle's latest ``BatteryState`` as its autopilot would hold it, from the
    same BATTERY_STATUS bytes (``BatteryStatusFrames``; ``battery_now`` in the loop, for the
    failsafes; the per-exchange list is ``history.battery``).
Mission time t = 0 is the first tick (the paper's scenario starts on the helix). With the
scenario's ``flight`` section the run is a whole flight instead (take-off -> helix -> landing,
mission time t = 0 at the helix start; rules and report: fleet/in_process_flight.py). A run
flies ``flight_duration_s`` of sim time, the same as ``hexa-fleet run`` through SITL.
"""
from __future__ import annotations

import gc
import math
import time

import numpy as np

from autopilot.control.broadcast_trigger import BroadcastTriggerParams
from autopilot.control.vehicle_controller import Measurement, NeighbourState, VehicleControllerConfig
from autopilot.mission.flight_manager import FlightManager
from autopilot.vehicle_setup import (broadcast_params, build_navigator, build_vehicle, flight_timing, scenario_graph,
                                     talks_on_bus)
from autopilot.vehicle_record import estimate_row
from autopilot.vehicle_tick import VehicleTick
from contracts.geodesy import GeoHome
from contracts.mission import Mission, mission_time_s
from contracts.raw_bundle import sensors_as_received
from contracts.mission_file import load_mission
from contracts.scenario import Scenario
from fleet.estimator_figures import estimator_error_figures
from fleet.history import RunHistory
from fleet.in_process_flight import FleetFailsafeSetup, FleetFlight
from fleet.report import vehicle_report
from simulator.battery_status import BatteryStatusFrames
from simulator.plant_factory import FleetSimulation

#: a run is declared diverged when a position error exceeds this [m] or a state is non-finite
DIVERGENCE_ERROR_M = 5.0


def build_vehicles(scenario: Scenario, mission: Mission, strategy: str,
                   extra_overrides: dict[str, float] | None = None) -> list[VehicleControllerConfig]:
    """Every vehicle's validated controller configuration (one graph check for the fleet)."""
    graph = scenario_graph(scenario)
    return [build_vehicle(scenario, mission, i, strategy, extra_overrides, graph)
            for i in range(scenario.fleet.n_vehicles)]


def run_strategy(scenario: Scenario, mission: Mission, strategy: str, duration_s: float | None,
                 broadcast: BroadcastTriggerParams | None = None,
                 extra_overrides: dict[str, float] | None = None,
                 failsafe: FleetFailsafeSetup | None = None) -> tuple[dict, RunHistory]:
    """Fly ``scenario`` with one triggering strategy; returns (run report, history).
    ``failsafe``: fences and injected link losses of a whole flight (in_process_flight.py)."""
    fleet = scenario.fleet
    n = fleet.n_vehicles
    duration_s = flight_duration_s(scenario, mission, duration_s)
    configs = build_vehicles(scenario, mission, strategy, extra_overrides)
    graph = scenario_graph(scenario)
    broadcast = broadcast or broadcast_params(scenario)
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    raw = sim.sensors is not None   # the raw feed (sensors.feed: raw): the vehicles fly on their estimators
    dt = fleet.dt_s
    K = fleet.exchange_steps  # physics steps per exchange: the controllers run once per K steps
    n_exchanges = int(round(duration_s / (K * dt)))  # as hexa-sim --duration
    n_ticks = n_exchanges * K
    hist = RunHistory.allocate(n_ticks, n)
    published: list[NeighbourState | None] = [None] * n
    prev_inbox: list[NeighbourState | None] = [None] * n
    received = [0] * n
    diverged_at = None
    offsets_arr = np.array([mission.offset(i) for i in range(n)], dtype=float)
    # per-tick records kept as Python lists (cheap appends), turned into arrays at the end
    rec_out: list[list] = [[] for _ in range(n)]
    rec_true: list[np.ndarray] = []
    rec_act: list[np.ndarray] = []
    in_nbrs = [c.in_neighbours for c in configs]
    noise = sim.noise
    battery_frames = BatteryStatusFrames(sim.battery) if sim.battery is not None else None
    est_log: list[list] = []     # raw feed, per exchange: each vehicle's pose estimate (NaN before alignment)
    est_truth: list[np.ndarray] = []  # ... and its true state then (pos, vel, euler)
    battery_log: list = []  # per exchange: each vehicle's latest BatteryState (None: no battery)
    f32, f64 = np.float32, np.float64
    concatenate, isfinite, absolute = np.concatenate, np.isfinite, np.abs
    flight = None
    if scenario.flight is None:  # the paper's run: every vehicle flies the helix from the first tick
        managers, failsafes = [FlightManager(mission, autostart=True) for _ in configs], [None] * n
    else:  # a whole flight (in_process_flight.py): each manager plans from its tick-0 pose
        flight = FleetFlight(flight_timing(scenario, mission), scenario.flight, mission, configs, failsafe)
        managers, failsafes = flight.managers, flight.failsafes
    vehicles = [VehicleTick(c, managers[i], broadcast, failsafes[i], publishes=talks_on_bus(graph, i),
                            navigator=build_navigator(scenario, i, GeoHome()) if raw else None)
                for i, c in enumerate(configs)]   # each vehicle's exchange, as in SITL
    act = refs = None  # of the current exchange, for record_step

    def record_step(j: int, true) -> bool:
        """Record the truth before physics step j of the exchange (and a flight's planned
        references there); True when the run diverged (the exchange ends there)."""
        nonlocal refs, diverged_at
        if j and flight is not None:
            refs = flight.between(true.time_us)
        true_rows = concatenate([true.pos_w_m, true.euler_rad], axis=1)
        rec_true.append(true_rows)
        rec_act.append(act)
        if flight is not None:
            ref_w = flight.ref_positions(refs, true.pos_w_m)
        else:
            ref_w = np.asarray(refs[0].pos_m if j == 0 else mission.helix.position(mission_time_s(true.time_us)))
            ref_w = ref_w + offsets_arr
        if not (isfinite(act).all() and isfinite(true_rows).all()) or \
                absolute(true.pos_w_m - ref_w).max() > DIVERGENCE_ERROR_M:
            diverged_at = mission_time_s(true.time_us) if flight is None else flight.rec_t[-1]
            return True
        return False

    t0 = time.perf_counter()
    # The loop creates no reference cycles (tuples, NamedTuples, arrays: freed by refcount), so
    # the cyclic GC only re-scans the growing per-tick records; off for the loop (~5 % of it).
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for x in range(n_exchanges):
            true = sim.true_state()
            time_us = true.time_us
            if raw:   # the raw feed: each vehicle's sensors as its autopilot decodes them
                sensors = sensors_as_received(*sim.sensors.sample(true))
            else:
                # the wire's state: noisy (noise model, one draw per exchange), rounded to float32 =
                # quantise_state, as rows of 12 Python floats (pos, vel, euler, omega) per vehicle
                noisy = noise.apply(true)
                rows = concatenate([noisy.pos_w_m, noisy.vel_w_mps, noisy.euler_rad, noisy.omega_b_rps],
                                   axis=1).astype(f32).tolist()
                on_ground = true.on_ground.tolist()
            if flight is not None and flight.finished:  # the exchange after the last disarm is not flown
                break                                   # (hexa-sim --until-landed)
            # what each autopilot holds of its pack at this exchange (BATTERY_STATUS, every 100 ms)
            battery_now = battery_frames.states_at_exchange(time_us) if battery_frames is not None else None
            battery_log.append(battery_now)
            inbox = list(published)  # what was published up to the previous exchange
            for i in range(n):  # received: neighbour messages that entered this exchange's computation
                for m in in_nbrs[i]:
                    if inbox[m] is not prev_inbox[m]:
                        received[i] += 1
            prev_inbox = inbox
            acts = []
            for i in range(n):
                vt = vehicles[i]
                if raw:
                    message = vt.step_raw(time_us, sensors[i], [inbox[m] for m in in_nbrs[i]])
                else:
                    r = rows[i]
                    meas_i = Measurement((r[0], r[1], r[2]), (r[3], r[4], r[5]), (r[6], r[7], r[8]),
                                         (r[9], r[10], r[11]))
                    message = vt.step(time_us, meas_i, on_ground[i], [inbox[m] for m in in_nbrs[i]])
                if message is not None:
                    published[i] = message
                acts.append(vt.out.actuators)
                rec_out[i].append(vt.out)
            refs = [vt.ref for vt in vehicles]
            if raw:
                est_log.append([estimate_row(vt.meas) for vt in vehicles])
                est_truth.append(concatenate([true.pos_w_m, true.vel_w_mps, true.euler_rad], axis=1))
            if flight is not None:
                flight.record_exchange(time_us, refs)
                flight.after_step(time_us, vehicles, battery_now)
            act = np.array(acts, dtype=f32).astype(f64)  # = quantise_actuators: the plant's float32 view
            # the answers' armed bit, held over the exchange: a flight's idle vehicle is disarmed
            armed = None if flight is None else np.array([r is not None for r in refs], dtype=bool)
            # the plant through the exchange, the answers held; truth recorded before every step
            if record_step(0, true) or sim.step_exchange(act, armed, K, stop=record_step) < K:
                break
    finally:
        if gc_was_enabled:
            gc.enable()
    ticks = len(rec_act)
    hist.n_ticks = ticks
    hist.t_s[:ticks] = (np.arange(ticks) * int(round(dt * 1e6))) / 1e6  # = mission_time_s(time_us)
    if ticks:
        tr = np.stack(rec_true[:ticks])
        hist.pos_w_m[:ticks] = tr[:, :, 0:3]
        hist.euler_rad[:ticks] = tr[:, :, 3:6]
        hist.actuators[:ticks] = np.stack(rec_act[:ticks])
        for i in range(n):
            o = rec_out[i]
            # one controller output per exchange, held over its K physics steps; events at its first
            hist.att_ref_rad[:ticks, i] = np.repeat([x.att_ref_rad for x in o], K, axis=0)[:ticks]
            hist.held_cmd[:ticks, i] = np.repeat([x.held_cmd for x in o], K, axis=0)[:ticks]
            hist.events[:ticks:K, i] = [x.fired for x in o][:len(range(0, ticks, K))]
            hist.barrier[:ticks, i] = np.repeat([x.barrier for x in o], K, axis=0)[:ticks]
        if flight is None:
            pos_ref = np.array([mission.helix.position(tk) for tk in hist.t_s[:ticks]])
            hist.ref_w_m[:ticks] = pos_ref[:, None, :] + offsets_arr[None, :, :]
        else:
            flight.fill(hist, ticks)
    wall = time.perf_counter() - t0
    hist.battery = battery_log if battery_frames is not None else None
    h = hist.trimmed()
    hv = h if flight is None else flight.helix_window(h)  # helix figures: 0 <= t < duration
    report = {
        "strategy": strategy,
        "diverged_at_s": diverged_at,
        "wall_s": wall,
        "vehicles": [vehicle_report(hv, mission, i, tuple(a.u_n for a in configs[i].params.attitude),
                                   vehicles[i].pub_seq, received[i]) for i in range(n)],
    }
    if raw:
        report["estimator"] = estimator_error_figures(np.array(est_log, dtype=float).reshape(-1, n, 9),
                                                      np.array(est_truth).reshape(-1, n, 9))
    if flight is not None:
        report["flight"] = flight.report(h, sim.true_state(), sim.battery)
        return report, h
    for i in range(n):
        assert tuple(report["vehicles"][i]["events"].values()) == vehicles[i].controller.event_counts()
    return report, h


def flight_duration_s(scenario: Scenario, mission: Mission, duration_s: float | None = None) -> float:
    """The sim seconds a run flies (SITL and in process alike): ``duration_s`` if given, else the
    scenario's; without either, the helix, or a whole flight's longest plan and its settling time
    (``flight_timing``) rounded up to whole exchanges (a whole flight ends earlier once every
    vehicle has landed and disarmed)."""
    if duration_s or scenario.duration_s:
        return duration_s or scenario.duration_s
    if scenario.flight is None:
        return mission.helix.duration_s
    fleet = scenario.fleet
    dt_us = int(round(fleet.dt_s * 1e6))
    ticks = int(math.ceil((flight_timing(scenario, mission).span_s + scenario.flight.settle_s) / fleet.dt_s))
    exchanges = -(-ticks // fleet.exchange_steps)
    return exchanges * fleet.exchange_steps * dt_us / 1e6


def run_scenario(scenario: Scenario, strategies: list[str], duration_s: float | None = None,
                 broadcast: BroadcastTriggerParams | None = None,
                 overrides: dict[str, float] | None = None) -> tuple[dict, dict[str, RunHistory]]:
    """All requested strategies; the JSON report (fleet/report.py) and the histories for plots."""
    mission = load_mission(scenario.mission_path)
    duration = flight_duration_s(scenario, mission, duration_s)
    t0 = time.perf_counter()
    runs, hists = [], {}
    for s in strategies:
        r, h = run_strategy(scenario, mission, s, duration, broadcast, overrides)
        runs.append(r)
        hists[s] = h
    return ({"scenario": scenario.path, "mode": scenario.mode, "runner": "in-process",
             "duration_s": duration, "dt_s": scenario.fleet.dt_s, "seed": scenario.fleet.seed,
             "noise": scenario.fleet.noise.__dict__, "overrides": dict(overrides or {}), "wall_s": time.perf_counter() - t0, "runs": runs}, hists)
