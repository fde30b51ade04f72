"""On the raw feed the bundle's HIL_STATE_QUATERNION is the truth for the record only: a vehicle
whose simulator sends a corrupted truth flies exactly the same. A real lockstep server on real
sockets serves one rigid six-rotor (missions/scenarios/fleet_flight.yaml's first vehicle, raw feed);
the client side is the autopilot's own exchange (``VehicleTick.step_raw`` on what
``LockstepClient.recv_raw`` decodes), answering with its actuators, twice: once with the truth
as it is, once with every HIL_STATE_QUATERNION built from a state far from it."""
from __future__ import annotations

import dataclasses
import threading
from pathlib import Path

import numpy as np
import yaml

from autopilot.lockstep_client import LinkClosed, LockstepClient
from autopilot.mission.flight_manager import FlightManager
from autopilot.vehicle_setup import broadcast_params, build_navigator, build_vehicle, flight_timing
from autopilot.vehicle_tick import VehicleTick
from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome
from contracts.mission_file import load_mission
from contracts.scenario import parse_scenario
from fleet.ports import free_base_port
from simulator.lockstep_server import LockstepServer, ServerConfig
from simulator.plant_factory import FleetSimulation

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
DURATION_S = 2.0      # alignment at 0.12 s, the mission's spin-up and the first of the climb


def _scenario():
    d = yaml.safe_load((MISSIONS / "scenarios" / "fleet_flight.yaml").read_text())
    d["mission"] = str(MISSIONS / "plans" / "paper_helix_fleet.yaml")
    d["vehicles"] = d["vehicles"][:1]
    d["graph"] = {"leader_gains": [1], "adjacency": [[0.0]]}
    sc = parse_scenario(d, "one.yaml")
    assert sc.fleet.sensors.raw       # the flying scenario's default feed
    return sc


class _Autopilot(threading.Thread):
    """The vehicle's exchange on the received raw ticks; records what it answers and the truth it
    was sent."""

    def __init__(self, sc, base: int) -> None:
        super().__init__(daemon=True)
        mission = load_mission(sc.mission_path)
        cfg = build_vehicle(sc, mission, 0)
        timing = flight_timing(sc, mission)
        flight = FlightManager(mission, autostart=True, options=timing.options, takeoff=sc.flight.takeoff,
                               land=sc.flight.land, offset_m=cfg.offset_m, helix_lead_s=timing.helix_lead_s)
        self.vt = VehicleTick(cfg, flight, broadcast_params(sc), None, publishes=False,
                              navigator=build_navigator(sc, 0, GeoHome()))
        self.client = LockstepClient(0, base_port=base, connect_timeout_s=20.0, recv_timeout_s=20.0)
        self.answers: list = []
        self.truths: list = []
        self.error: str | None = None

    def run(self) -> None:
        try:
            self.client.connect()
            while True:
                tick = self.client.recv_raw()
                self.vt.step_raw(tick.time_us, tick.sensors, [])
                out = self.vt.out.actuators
                self.client.send_actuators(tick.time_us, out, armed=self.vt.ref is not None)
                self.answers.append((tick.time_us, tuple(out), self.vt.ref is not None))
                self.truths.append(tick.truth)
        except LinkClosed:
            pass
        except Exception as err:  # noqa: BLE001 - reported by the test
            self.error = repr(err)
        finally:
            self.client.close()


def _fly(corrupt: bool):
    sc = _scenario()
    fleet = sc.fleet
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    base = free_base_port(1)
    server = LockstepServer(sim.plant, ServerConfig(base_port=base, duration_s=DURATION_S,
                                                    exchange_steps=fleet.exchange_steps, connect_timeout_s=20.0),
                            advance=sim.step, battery=sim.battery, sensors=sim.sensors)
    if corrupt:   # every HIL_STATE_QUATERNION from a state 50 m away, tumbling, at 20 m/s
        encode = server._raw_encoder.encode

        def corrupted(truth: FleetState, *args, **kwargs):
            wrong = dataclasses.replace(truth, pos_w_m=truth.pos_w_m + 50.0, vel_w_mps=truth.vel_w_mps + 20.0,
                                        quat_wb=np.array([[0.0, 1.0, 0.0, 0.0]]),
                                        omega_b_rps=truth.omega_b_rps + 3.0)
            return encode(wrong, *args, **kwargs)
        server._raw_encoder.encode = corrupted
    server.listen()
    ap = _Autopilot(sc, base)
    ap.start()
    summary = server.run()
    ap.join(20)
    assert ap.error is None, ap.error
    assert summary.ticks == round(DURATION_S / fleet.exchange_dt_s) == len(ap.answers)
    return ap


def test_a_corrupted_truth_changes_nothing_the_vehicle_does():
    plain, corrupted = _fly(False), _fly(True)
    assert plain.answers == corrupted.answers
    # not vacuous: the truth on the wire did differ, and the vehicle flew (armed, rotors commanded)
    assert all(a.lat_e7 != b.lat_e7 and a.quat_ned_frd != b.quat_ned_frd
               for a, b in zip(plain.truths, corrupted.truths))
    assert sum(armed for _, _, armed in plain.answers) > 500
    assert max(max(act) for _, act, _ in plain.answers) > 0.3
