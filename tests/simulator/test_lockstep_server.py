"""The lockstep server over real TCP: barrier, time stamps, anomalies, faults, determinism."""
from __future__ import annotations

import time

import numpy as np
import pytest


from contracts.lockstep_codec import quantise_state
from contracts.scenario import FleetConfig, NoiseConfig, PlantConfig, Spawn
from fleet.ports import free_base_port
from simulator.lockstep_server import LockstepServer, ServerConfig
from simulator.plant_factory import FleetSimulation

from lockstep_harness import REPO, ScriptedClient, SimProcess, answer


@pytest.fixture
def sims(tmp_path):
    started: list[SimProcess] = []
    clients: list[ScriptedClient] = []

    def start(n, *args, scripts, use_vehicles=True):
        sim = SimProcess(tmp_path, n, *args, use_vehicles=use_vehicles)
        started.append(sim)
        cs = [ScriptedClient(i, sim.base, s) for i, s in enumerate(scripts)]
        clients.extend(cs)
        for c in cs:
            c.start()
        return sim, cs

    yield start
    for c in clients:
        c.release()
    for s in started:
        s.close()


def test_barrier_slow_client_delays_everybody_and_dt_is_exact(sims):
    sent0: list[float] = []

    def slow(client, k, ts):
        if k < 10:
            time.sleep(0.004)
        sent0.append(time.monotonic())
        client.send_actuators(ts.time_us, (0.0,) * 6)
        return True

    sim, (c0, c1) = sims(2, "--duration", "0.05", scripts=[slow, answer()])
    assert sim.wait(30) == 0, sim.stderr
    for c in (c0, c1):
        c.join(10)
        times = [t.time_us for t in c.ticks]
        assert len(times) == 50
        assert np.all(np.diff(times) == 1000)  # stamps advance by exactly dt
    # vehicle 2 never receives tick k+1 before vehicle 1 answered tick k
    for k in range(49):
        assert c1.recv_wall[k + 1] >= sent0[k], k
    assert "done: 50 ticks, sim 0.050 s" in sim.stderr and "anomalies: none" in sim.stderr


def test_duplicated_and_stale_answers_are_reported(sims):
    def naughty(client, k, ts):
        client.send_actuators(ts.time_us, (0.0,) * 6)
        if k == 3:
            client.send_actuators(ts.time_us, (0.0,) * 6)  # duplicate
        if k == 6:
            client.send_actuators(ts.time_us - 4000, (0.0,) * 6)  # stale (tick 2)
        if k == 8:
            client.send_raw(b"\x01\x02junk")  # not MAVLink
        return True

    sim, _ = sims(2, "--duration", "0.02", scripts=[answer(), naughty])
    assert sim.wait(30) == 0, sim.stderr
    err = sim.stderr
    assert "vehicle sysid 2 at tick" in err and "duplicated answer: time_usec=3000" in err
    assert "stale answer: time_usec=2000" in err
    assert "malformed frame: 6 bytes that are not MAVLink 2" in err
    assert "duplicated answer 1" in err and "stale answer 1" in err  # summary counts


def test_silent_vehicle_is_reported_by_id_and_exits_nonzero(sims):
    def goes_silent(client, k, ts):
        if k == 5:
            return False
        client.send_actuators(ts.time_us, (0.0,) * 6)
        return True

    sim, _ = sims(2, "--silent-timeout", "0.5", scripts=[answer(), goes_silent])
    t0 = time.monotonic()
    rc = sim.wait(10)
    assert rc == 1
    assert time.monotonic() - t0 < 5.0
    lines = sim.stderr.strip().splitlines()
    assert lines[-1] == "hexa-sim: vehicle sysid 2 silent at tick 5 (t=0.005000 s) for 0.5 s"


def test_closed_connection_is_reported_immediately(sims):
    def closes(client, k, ts):
        if k == 3:
            client.close()
            return False
        client.send_actuators(ts.time_us, (0.0,) * 6)
        return True

    sim, _ = sims(2, "--silent-timeout", "20", scripts=[closes, answer()])
    assert sim.wait(10) == 1
    assert "vehicle sysid 1 closed the connection at tick 3 (t=0.003000 s)" in sim.stderr.splitlines()[-1]


def test_drop_policy_holds_last_command_and_the_rest_fly_on(sims):
    def goes_silent(client, k, ts):
        if k == 2:
            return False
        client.send_actuators(ts.time_us, (0.25,) * 6)
        return True

    sim, (c0, c1) = sims(2, "--silent-timeout", "0.3", "--on-silent", "drop", "--duration", "0.03",
                         scripts=[answer(), goes_silent])
    assert sim.wait(20) == 0, sim.stderr
    c0.join(10)
    assert len(c0.ticks) == 30
    err = sim.stderr
    assert "vehicle sysid 2 silent at tick 2" in err and "DROPPED" in err and "0.25" in err
    assert "dropped sysids: 2" in err


def test_answer_from_the_future_and_missing_lockstep_flag_are_faults(sims):
    def future(client, k, ts):
        client.send_actuators(ts.time_us + (1000 if k == 4 else 0), (0.0,) * 6)
        return True

    def no_flag(client, k, ts):
        client.send_actuators(ts.time_us, (0.0,) * 6, lockstep=k != 2)
        return True

    sim, _ = sims(1, scripts=[future])
    assert sim.wait(10) == 1
    assert "vehicle sysid 1 at tick 4 (t=0.004000 s): answer from the future" in sim.stderr
    sim2, _ = sims(1, scripts=[no_flag])
    assert sim2.wait(10) == 1
    assert "vehicle sysid 1 at tick 2 (t=0.002000 s): answer without the lockstep flag" in sim2.stderr


def test_free_wheel_resends_tick0_until_first_answer(sims):
    def late(client, k, ts):
        if k < 2:
            return True  # do not answer the first two copies of tick 0 ...
        n = 3 if k == 2 else 1  # ... then answer all three copies (two are expected echoes)
        for _ in range(n):
            client.send_actuators(ts.time_us, (0.0,) * 6)
        return True

    sim, (c,) = sims(1, "--duration", "0.01", scripts=[late])
    assert sim.wait(20) == 0, sim.stderr
    c.join(10)
    times = [t.time_us for t in c.ticks]
    n0 = times.count(0)
    assert n0 >= 3 and times[:n0] == [0] * n0  # sim time did not advance while free-wheeling
    assert times[n0:] == list(range(1000, 10000, 1000))
    gaps = np.diff(c.recv_wall[:3])
    assert np.all(gaps > 0.05)  # resent on a wall-clock period (0.1 s), not in a busy loop
    err = sim.stderr
    assert "duplicated" not in err and "stale" not in err and "free-wheel echo" in err


def _noisy_scenario(tmp_path):
    p = tmp_path / "noisy.yaml"
    p.write_text(f"""
mission: {REPO / 'missions' / 'plans' / 'paper_helix.yaml'}
mode: cascade
dt_s: 0.001
seed: 7
plant: {{kind: rigid, airframe: hexa_2kg}}
wind: {{mean_w_mps: [1.0, 0.0, 0.0], gust_std_mps: 0.5}}
noise: {{position_std_m: 0.01, velocity_std_mps: 0.02, angle_std_rad: 0.001, rate_std_rps: 0.01}}
graph: {{leader_gains: [1, 0], adjacency: [[0, 0], [1, 0]]}}
vehicles:
  - {{position_m: [0.0, 0.0, 1.0]}}
  - {{position_m: [2.0, 0.0, 1.0], euler_rad: [0.1, 0.0, 0.3]}}
""")
    return p


def test_two_runs_with_the_same_seed_are_bit_identical(sims, tmp_path):
    scenario = _noisy_scenario(tmp_path)
    runs = []
    for _ in range(2):
        sim, cs = sims(2, "--scenario", str(scenario), "--duration", "0.05", scripts=[answer(0.6), answer(0.6)],
                       use_vehicles=False)
        assert sim.wait(30) == 0, sim.stderr
        for c in cs:
            c.join(10)
        runs.append([b"".join(getattr(t.state, f).tobytes() for t in c.ticks
                              for f in ("pos_w_m", "vel_w_mps", "quat_wb", "euler_rad", "euler_rate_rps"))
                     for c in cs])
        assert all(len(c.ticks) == 50 for c in cs)
        z = np.array([t.state.pos_w_m[0, 2] for t in cs[0].ticks])
        assert np.std(np.diff(z)) > 1e-4  # the noise is on: states are not trivially equal
    assert runs[0] == runs[1]


def test_quantise_state_equals_what_the_client_decodes(tmp_path):
    fleet = FleetConfig(plant=PlantConfig(kind="rigid"), seed=3,
                        spawns=(Spawn((0.0, 0.0, 1.0), (0.1, -0.2, 0.3)), Spawn((1.0, 2.0, 3.0))),
                        noise=NoiseConfig(position_std_m=0.1, angle_std_rad=0.01, rate_std_rps=0.1))
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    sent = []

    def measure(truth):
        s = sim.noise.apply(truth)
        sent.append(s)
        return s

    base = free_base_port(2)
    server = LockstepServer(sim.plant, ServerConfig(base_port=base, duration_s=0.02, connect_timeout_s=10),
                            measure=measure, advance=sim.step)
    server.listen()
    clients = [ScriptedClient(i, base, answer(0.55)) for i in range(2)]
    for c in clients:
        c.start()
    summary = server.run()
    for c in clients:
        c.join(10)
    assert summary.ticks == 20 and len(sent) == 20
    fields = ("pos_w_m", "vel_w_mps", "euler_rad", "quat_wb", "omega_b_rps", "euler_rate_rps", "on_ground")
    for k, s in enumerate(sent):
        q = quantise_state(s)
        for i, c in enumerate(clients):
            got = c.ticks[k].state
            assert got.time_us == s.time_us == 1000 * k
            for f in fields:
                assert getattr(got, f)[0].tobytes() == getattr(q, f)[i].tobytes(), (k, i, f)


def test_framing_anomalies_on_answers_are_reported_and_the_run_goes_on(sims):
    """What the answer fast path must hand to the generic parser: a skipped sequence number,
    a BUS_SEQ that goes back, an unexpected NAMED_VALUE_INT, an extra HEARTBEAT, two frames
    split over two writes. Each is reported once, in one line; the run completes."""
    from contracts.lockstep_codec import actuator_frame, bus_seq_frame, heartbeat_frame, named_value_int_frame

    def odd(client, k, ts):
        sysid = client.sysid
        bus = 10 + k
        if k == 3:
            client.next_seq()  # a frame "lost": the answer's seq skips one
        if k == 6:
            bus = 2  # back from 15
        pre = bus_seq_frame(bus, client.next_seq(), sysid)
        if k == 8:
            pre += named_value_int_frame(client.next_seq(), sysid, 1, "FOO", 7)
        if k == 10:
            pre += heartbeat_frame(client.next_seq(), sysid, 1, 13, 0)
        ans = actuator_frame(ts.time_us, (0.0,) * 6, client.next_seq(), sysid)
        if k == 12:
            client.send_raw(pre + ans[:9])
            time.sleep(0.01)   # the frame's two halves reach the simulator in two reads
            client.send_raw(ans[9:])
        else:
            client.send_raw(pre + ans)
        return True

    sim, _ = sims(2, "--duration", "0.02", scripts=[answer(), odd])
    assert sim.wait(30) == 0, sim.stderr
    err = sim.stderr
    assert err.count("sequence gap:") == 1 and "sysid 2 at tick 3 (t=0.003000 s): sequence gap" in err, err
    assert "bus sequence went back: BUS_SEQ 2 ignored" in err
    assert "unexpected message: NAMED_VALUE_INT 'FOO' ignored" in err
    assert "done: 20 ticks" in err and "sequence gap 1" in err and "malformed" not in err


def test_answer_with_another_system_id_is_a_fault(sims):
    from contracts.lockstep_codec import actuator_frame

    def impostor(client, k, ts):
        client.send_raw(actuator_frame(ts.time_us, (0.0,) * 6, client.next_seq(), 7 if k == 4 else client.sysid))
        return True

    sim, _ = sims(2, "--duration", "0.02", scripts=[answer(), impostor])
    assert sim.wait(30) == 1
    assert "sent system id 7, expected 2" in sim.stderr.strip().splitlines()[-1]
