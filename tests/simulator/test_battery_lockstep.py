"""BATTERY_STATUS on the lockstep (contracts/LOCKSTEP.md "Battery"): the frame's fields read by
pymavlink (the independent decoder) against the documented layout, the bundle fast path with
the frame, and a real hexa-sim process: the announcement, the frames at tick 0 and at the first
exchange at or after every 100 ms, what ``LockstepClient`` hands on as ``tick.battery``, a
disarmed vehicle on the avionics current alone, and the same states as a local replay of the
same commands through the simulator's model (FleetSimulation + BatteryStatusFrames)."""
from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from contracts import lockstep_codec as codec
from contracts.airframe import load_airframe
from contracts.battery_state import (BATTERY_STATUS_PERIOD_US, MSG_BATTERY_STATUS, BatteryState,
                                     decode_battery_status, encode_battery_status)
from contracts.mavlink_frame import FrameParser, encode_frame
from contracts.scenario import FleetConfig, PlantConfig, Spawn
from simulator.battery_status import BatteryStatusFrames
from simulator.bundle_encoder import BundleEncoder
from simulator.plant_factory import FleetSimulation

from lockstep_harness import ScriptedClient, SimProcess

HOVER = load_airframe("hexa_2kg").hover_command()


def _parse(frame_bytes: bytes):
    return mav.MAVLink(None).parse_buffer(frame_bytes)


def test_the_payload_is_the_documented_battery_status_for_pymavlink():
    v, i, q, e, soc = (np.array([16.2424, 14.0]), np.array([18.584, 0.3]), np.array([1234.4, 0.6]),
                       np.array([71_049.0, 40.0]), np.array([0.8234, -0.01]))
    payloads = encode_battery_status(v, i, q, e, soc, soc <= 0.0, np.array([False, True]))
    st = codec_state(2)
    out, lens = BundleEncoder(2).encode(st, codec.ned_wire_values(st), None, payloads)
    for k in range(2):
        msgs = _parse(out[k, :lens[k]].tobytes())
        assert [m.get_type() for m in msgs] == ["EXTENDED_SYS_STATE", "ATTITUDE", "DEBUG_VECT", "BATTERY_STATUS",
                                                "ODOMETRY"]
        b = msgs[3]
        assert b.voltages == [round(v[k] * 1000)] + [65535] * 9
        assert (b.current_battery, b.current_consumed, b.energy_consumed) == (round(i[k] * 100), round(q[k]),
                                                                              round(e[k] / 100))
        assert b.battery_remaining == (82, 0)[k]
        assert (b.id, b.battery_function, b.type, b.temperature) == (0, mav.MAV_BATTERY_FUNCTION_ALL,
                                                                     mav.MAV_BATTERY_TYPE_LIPO, 32767)
        assert (b.time_remaining, b.charge_state, b.mode) == (0, 0, 0) and b.voltages_ext == [0, 0, 0, 0]
        assert b.fault_bitmask == (0, mav.MAV_BATTERY_FAULT_DEEP_DISCHARGE | mav.MAV_BATTERY_FAULT_OVER_CURRENT)[k]
        got = decode_battery_status(FrameParser().feed(out[k, :lens[k]].tobytes())[3].payload, 7)
        assert got == BatteryState(7, b.voltages[0] / 1000, b.current_battery / 100, b.current_consumed,
                                   b.energy_consumed * 100.0, b.battery_remaining / 100, k == 1, k == 1)
        assert got.healthy == (k == 0)


def codec_state(n: int):
    from contracts.fleet_state import FleetState
    z = np.zeros((n, 3))
    return FleetState(time_us=123_000, pos_w_m=z, vel_w_mps=z, euler_rad=z, quat_wb=np.tile([1.0, 0, 0, 0], (n, 1)),
                      omega_b_rps=z, euler_rate_rps=z, on_ground=np.ones(n, dtype=bool))


@pytest.mark.parametrize("relay", [False, True])
def test_bundle_fast_path_takes_the_battery_frame_as_an_extra(relay):
    st = codec_state(3)
    payloads = encode_battery_status(np.full(3, 15.0), np.full(3, 2.0), np.zeros(3), np.zeros(3), np.ones(3),
                                     np.zeros(3, bool), np.zeros(3, bool))
    out, lens = BundleEncoder(3).encode(st, codec.ned_wire_values(st), [5, 6, 7] if relay else None, payloads)
    for k in range(3):
        data = out[k, :lens[k]].tobytes()
        fast = codec.decode_vehicle_bundle(data)
        assert fast is not None and [f.msg_id for f in fast[4]] == [codec.MSG_DEBUG_FLOAT_ARRAY] * relay + [147]
        assert fast[4][-1].payload == FrameParser().feed(data)[-2].payload
    # out of order (the battery frame before the relay) or twice: not a bundle of the contract
    frames = FrameParser().feed(out[0, :lens[0]].tobytes())
    def again(order):
        return b"".join(encode_frame(frames[j].msg_id, frames[j].payload, n, 1, 25) for n, j in enumerate(order))
    assert codec.decode_vehicle_bundle(again(range(len(frames)))) is not None
    if relay:
        assert codec.decode_vehicle_bundle(again([0, 1, 2, 4, 3, 5])) is None
    else:
        assert codec.decode_vehicle_bundle(again([0, 1, 2, 3, 3, 4])) is None


# ---------------------------------------------------------------- a real hexa-sim process

@pytest.fixture
def sims(tmp_path):
    started: list = []

    def start(n, *args, scripts):
        sim = SimProcess(tmp_path, n, *args)
        cs = [ScriptedClient(i, sim.base, s) for i, s in enumerate(scripts)]
        started.append((sim, cs))
        for c in cs:
            c.start()
        return sim, cs

    yield start
    for sim, cs in started:
        for c in cs:
            c.release()
        sim.close()


def _commands(k: int) -> tuple[tuple[float, ...], bool]:
    """Vehicle 1's scripted answer at tick k: spin up to climb power, then hover (armed)."""
    return ((0.7,) * 6 if k < 40 else (HOVER,) * 6), True


def _script(vehicle: int):
    def script(client, k, ts):
        controls, armed = _commands(k) if vehicle == 0 else ((0.8,) * 6, False)   # vehicle 2: disarmed
        client.send_actuators(ts.time_us, controls, armed=armed)
        return True
    return script


def test_hexa_sim_sends_battery_status_at_the_documented_period_and_the_client_keeps_the_latest(sims):
    dt_x_us, duration_s = 3000, 0.5                    # 3 ms exchanges: multiples of 100 ms fall between
    sim, clients = sims(2, "--exchange-dt", "0.003", "--duration", repr(duration_s), scripts=[_script(0), _script(1)])
    assert sim.wait(30) == 0, sim.stderr
    assert "battery 4S 5000 mAh (BATTERY_STATUS every 100 ms of sim time)" in sim.stderr
    for c in clients:
        c.join(10)
    n_ticks = round(duration_s * 1e6 / dt_x_us)
    times = [k * dt_x_us for k in range(n_ticks)]
    expect_frames = [0] + [next(t for t in times if t >= m) for m in range(100_000, times[-1] + 1, 100_000)]
    assert expect_frames == [0, 102_000, 201_000, 300_000, 402_000]

    # the same commands through the simulator's own model, in this process
    fleet = FleetConfig(plant=PlantConfig(), spawns=tuple(Spawn(position_m=(2.0 * i, 0.0, 0.0)) for i in range(2)),
                        exchange_steps=3)
    local = FleetSimulation(fleet, np.random.default_rng(1))
    frames = BatteryStatusFrames(local.battery)
    for c in clients:
        assert c.error == "the simulator closed the lockstep link" and c.client.announcement.has_battery
        assert c.client.announcement.battery_period_us == BATTERY_STATUS_PERIOD_US
    for k, t in enumerate(times):
        want = frames.states_at_exchange(t)
        for i, c in enumerate(clients):
            ts = c.ticks[k]
            carried = [f for f in ts.extras if f.msg_id == MSG_BATTERY_STATUS]
            assert len(carried) == (t in expect_frames), (i, t)
            assert ts.battery == want[i], (i, t)                       # the latest, as the simulator computes
            assert ts.battery.time_us == max(x for x in expect_frames if x <= t)
        acts = np.array([_commands(k)[0], (0.8,) * 6])
        for _ in range(3):
            local.step(acts, np.array([True, False]))
    armed, disarmed = clients[0].ticks[-1].battery, clients[1].ticks[-1].battery
    # the disarmed vehicle (rotors commanded, armed bit clear) draws the avionics' 0.3 A only
    assert {c.ticks[k].battery.current_a for c in clients[1:] for k in range(n_ticks)} == {0.3}
    assert disarmed.consumed_mah == round(0.3 * 0.402 / 3.6) == 0
    assert armed.current_a > 10.0 and armed.consumed_mah >= 1 and armed.voltage_v < disarmed.voltage_v
    assert armed.remaining_frac == disarmed.remaining_frac == 1.0 and armed.healthy


def test_a_plant_without_battery_announces_none_and_sends_no_frame(sims):
    sim, (c,) = sims(1, "--plant", "paper", "--airframe", "paper", "--duration", "0.25",
                     scripts=[lambda client, k, ts: client.send_actuators(ts.time_us, (0.0,) * 6) or True])
    assert sim.wait(30) == 0, sim.stderr
    c.join(10)
    assert "no battery" in sim.stderr and not c.client.announcement.has_battery
    assert len(c.ticks) == 250 and all(t.battery is None and not t.extras for t in c.ticks)
