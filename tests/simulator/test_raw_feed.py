"""The raw feed on the lockstep wire (contracts/LOCKSTEP.md "The raw feed").

* Its bundles parse with pymavlink (an independent implementation of common.xml: fields and
  CRC), in the contract's order, with the values of the sensor models' samples; the
  ``fields_updated`` bits and the HIL_GPS frames come on the schedule computed here from the
  rates and the delay alone.
* Over a real TCP socket and a real lockstep server, what ``LockstepClient.recv_raw`` decodes
  equals, field for field, what the in-process twin (``sensors_as_received``) makes of the same
  samples, over a few hundred exchanges of a flying fleet with GPS, magnetometer and barometer
  updates.
* Free-wheel resends of tick 0 carry the same payloads (the sensors sampled once); each receive
  path refuses the other feed's bundle with one line; ``recv_raw`` decodes coalesced and split
  streams as its fast path does and names what is not a raw bundle.
* The sensors' random stream leaves the wind and noise streams unchanged.
"""
from __future__ import annotations

import dataclasses
import re
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from pymavlink.dialects.v20 import common as mav

from autopilot.lockstep_client import LinkClosed, LockstepClient, LockstepClientError
from contracts.geodesy import GeoHome, geo_to_w
from contracts.raw_bundle import sensors_as_received
from contracts.raw_sensors import UPDATED_BARO, UPDATED_IMU, UPDATED_MAG
from contracts.scenario import NoiseConfig, parse_scenario
from contracts.sensor_models import SensorConfig
from fleet.ports import free_base_port
from simulator.battery_status import BatteryStatusFrames
from simulator.lockstep_server import LockstepError, LockstepServer, ServerConfig
from simulator.plant_factory import FleetSimulation
from simulator.raw_bundle_encoder import RawBundleEncoder
from simulator.sensors import SensorSuite

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
EXCHANGES = 400          # 0.8 s at the 2 ms exchange: GPS fixes delivered at 120, 320, 520 and 720 ms
COMMAND = 0.55           # rotor command: the vehicles sink and accelerate (the specific force moves)


def _fleet(n: int = 2, feed: str = "raw"):
    d = yaml.safe_load((MISSIONS / "scenarios" / "flight_helix.yaml").read_text())
    d["mission"] = str(MISSIONS / "plans" / "flight_helix_mission.yaml")
    del d["noise"]
    d["vehicles"] = d["vehicles"][:n]
    d["graph"] = {"leader_gains": [1] * n, "adjacency": [[0] * n for _ in range(n)]}
    d["sensors"] = {"feed": feed}
    fleet = parse_scenario(d, "raw.yaml").fleet
    assert fleet.exchange_steps == 2 and fleet.sensors.raw == (feed == "raw")
    return fleet


def _commands(n: int, k: int) -> np.ndarray:
    """Rotor commands with a slow differential, so the attitude and the rates move too."""
    c = np.full((n, 6), COMMAND)
    c[:, 0::2] += 0.02 * np.sin(0.01 * k)
    return c


def _f32(x) -> float:
    return float(np.float32(x))


def test_raw_bundles_parse_with_pymavlink_on_the_sensor_schedule():
    fleet = _fleet()
    n = fleet.n_vehicles
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    enc = RawBundleEncoder(n, GeoHome())
    battery = BatteryStatusFrames(sim.battery)
    parsers = [mav.MAVLink(None) for _ in range(n)]
    prev_mag = [None] * n
    gps_at: dict[int, list[int]] = {i: [] for i in range(n)}
    truths = []
    mag_count = baro_count = 0
    for k in range(EXCHANGES):
        truth = sim.true_state()
        truths.append(truth)
        imu, fixes = sim.sensors.sample(truth)
        relay = [3 * k, 3 * k + 1] if k % 2 else None      # the bus relay on every other exchange
        bundles = enc.encode(truth, imu, fixes, sim.sensors.specific_force_frd_mps2, relay,
                             battery.at_exchange(truth.time_us))
        t = truth.time_us
        assert t == 2000 * k
        for i in range(n):
            msgs = parsers[i].parse_buffer(bundles[i])   # raises on a CRC mismatch
            types = [m.get_type() for m in msgs]
            with_gps = any(f.vehicle == i for f in fixes)
            assert types == ["HIL_STATE_QUATERNION"] + ["HIL_GPS"] * with_gps + ["DEBUG_FLOAT_ARRAY"] * (k % 2) \
                + ["BATTERY_STATUS"] * (k % 50 == 0) + ["HIL_SENSOR"], (k, types)
            if relay is not None:
                dfa = msgs[-2 - (k % 50 == 0)]
                assert dfa.name == "BUS_SEQ" and dfa.time_usec == t and list(dfa.data[:3]) == [3 * k, 3 * k + 1, 0]
            assert all(m.get_srcSystem() == i + 1 and m.get_srcComponent() == 25 for m in msgs)
            s = msgs[-1]
            assert s.time_usec == t and msgs[0].time_usec == t
            assert (s.xacc, s.yacc, s.zacc) == tuple(map(_f32, imu.accel_frd_mps2[i]))
            assert (s.xgyro, s.ygyro, s.zgyro) == tuple(map(_f32, imu.gyro_frd_rps[i]))
            assert (s.abs_pressure, s.pressure_alt, s.temperature) == \
                (_f32(imu.abs_pressure_hpa[i]), _f32(imu.pressure_alt_m[i]), _f32(imu.temperature_degc[i]))
            assert s.diff_pressure == 0.0 and s.id == 0
            # honest fields_updated: IMU always; the magnetometer every 10 ms, the barometer every 20 ms
            mag_due, baro_due = t % 10_000 == 0, t % 20_000 == 0
            assert s.fields_updated == UPDATED_IMU | (UPDATED_MAG if mag_due else 0) | (UPDATED_BARO if baro_due else 0)
            mag = (s.xmag, s.ymag, s.zmag)
            if not mag_due:
                assert mag == prev_mag[i]           # a field not updated holds its last sample
            prev_mag[i] = mag
            mag_count += mag_due
            baro_count += baro_due
            if with_gps:
                gps_at[i].append(t)
                g = msgs[1]
                assert g.time_usec == t and g.fix_type == 6 and g.satellites_visible == 16
                # measured 120 ms before its delivery: within a few centimetres of the truth then
                then = truths[k - 60]
                x, y = geo_to_w(GeoHome(), g.lat * 1e-7, g.lon * 1e-7)
                assert abs(x - then.pos_w_m[i, 0]) < 0.1 and abs(y - then.pos_w_m[i, 1]) < 0.1
                assert abs(g.alt * 1e-3 - GeoHome().alt_m - then.pos_w_m[i, 2]) < 0.15
                assert abs(g.vd * 1e-2 + then.vel_w_mps[i, 2]) < 0.1
        for _ in range(fleet.exchange_steps):
            sim.step(_commands(n, k), np.ones(n, dtype=bool))
    assert gps_at == {i: [120_000, 320_000, 520_000, 720_000] for i in range(n)}
    assert mag_count == n * EXCHANGES // 5 and baro_count == n * EXCHANGES // 10
    assert truths[-1].vel_w_mps[0, 2] < -0.5          # not vacuous: the vehicles moved


class _Recorder:
    """The server's sensor suite, every sample it hands out recorded (what the twin starts from)."""

    def __init__(self, suite: SensorSuite) -> None:
        self.suite = suite
        self.samples: list = []
        sample = suite.sample

        def recorded(truth):
            out = sample(truth)
            self.samples.append(out)
            return out
        suite.sample = recorded


class _RawClient(threading.Thread):
    def __init__(self, i: int, base: int, answer_after: int = 1) -> None:
        super().__init__(daemon=True)
        self.client = LockstepClient(i, base_port=base, connect_timeout_s=20.0, recv_timeout_s=20.0)
        self.i = i
        self.answer_after = answer_after     # receive this many bundles of tick 0 before answering it
        self.ticks: list = []
        self.error: str | None = None

    def run(self) -> None:
        try:
            self.client.connect()
            k = 0
            while True:
                tick = self.client.recv_raw()
                self.ticks.append(tick)
                if len(self.ticks) < self.answer_after:
                    continue
                self.client.send_actuators(tick.time_us, tuple(float(x) for x in _commands(1, k)[0]))
                k += 1
        except LinkClosed:
            pass
        except Exception as err:  # noqa: BLE001 - reported by the test
            self.error = repr(err)
        finally:
            self.client.close()


def _serve(fleet, sim, clients_of, duration_s: float, freewheel_s: float = 0.1):
    base = free_base_port(fleet.n_vehicles)
    server = LockstepServer(sim.plant, ServerConfig(base_port=base, duration_s=duration_s,
                                                    exchange_steps=fleet.exchange_steps,
                                                    freewheel_period_s=freewheel_s, connect_timeout_s=20.0),
                            advance=sim.step, battery=sim.battery, sensors=sim.sensors)
    server.listen()
    clients = clients_of(base)
    for c in clients:
        c.start()
    summary = server.run()
    for c in clients:
        c.join(10)
    return summary, clients


def test_the_in_process_twin_equals_what_the_client_decodes_off_a_real_socket():
    fleet = _fleet()
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    rec = _Recorder(sim.sensors)
    summary, clients = _serve(fleet, sim, lambda base: [_RawClient(i, base) for i in range(fleet.n_vehicles)],
                              EXCHANGES * fleet.exchange_dt_s)
    assert summary.ticks == EXCHANGES and summary.anomalies == {}
    assert len(rec.samples) == EXCHANGES
    for c in clients:
        assert c.error is None, c.error
        assert len(c.ticks) == EXCHANGES
    gps = mag = baro = 0
    for k, (imu, fixes) in enumerate(rec.samples):
        twin = sensors_as_received(imu, fixes)
        for c in clients:
            got = c.ticks[k]
            assert got.time_us == got.sensors.time_us == got.truth.time_us == imu.time_us
            assert got.sensors == twin[c.i], (k, c.i, got.sensors, twin[c.i])
            assert (k % 50 == 0) == any(f.msg_id == 147 for f in got.extras)
        gps += sum(s.gps is not None for s in twin)
        mag += sum(s.mag_updated for s in twin)
        baro += sum(s.baro_updated for s in twin)
    # not vacuous: every sensor updated, the fixes are restamped, the vehicles flew
    assert (gps, mag, baro) == (4 * 2, 80 * 2, 40 * 2)
    fix = next(t.sensors.gps for t in clients[1].ticks if t.sensors.gps is not None)
    assert fix.vehicle == 1 and fix.measured_us == fix.time_us == 120_000
    last = clients[0].ticks[-1]
    assert last.truth.vel_ned_cmps[2] > 50 and last.sensors.accel_frd_mps2 != clients[0].ticks[1].sensors.accel_frd_mps2
    with pytest.raises(AttributeError):
        last.pos_w_m                               # a raw tick carries no state  # noqa: B018


def test_free_wheel_resends_tick_0_with_the_same_payloads_and_samples_once():
    fleet = _fleet(n=1)
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    rec = _Recorder(sim.sensors)
    summary, (c,) = _serve(fleet, sim, lambda base: [_RawClient(0, base, answer_after=3)], 0.01, freewheel_s=0.02)
    assert c.error is None, c.error
    first, *resent = c.ticks[:3]
    assert all(t.sensors == first.sensors and t.truth == first.truth and t.time_us == 0 for t in resent)
    assert all([(f.msg_id, f.payload) for f in t.extras] == [(147, first.extras[0].payload)]
               for t in resent)                                          # tick 0's BATTERY_STATUS again
    assert len(rec.samples) == summary.ticks == 5 and len(c.ticks) == 3 + 4
    assert summary.anomalies == {}


@pytest.mark.parametrize("feed, method, message", [
    ("raw", "recv_vehicle", "the simulator sends the raw sensor feed \\(HIL_SENSOR bundles\\): receive them with recv_raw"),
    ("state", "recv_raw", "the simulator sends the state feed \\(ODOMETRY bundles\\): receive them with recv_vehicle"),
])
def test_each_receive_path_refuses_the_other_feeds_bundle(feed, method, message):
    fleet = _fleet(n=1, feed=feed)
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    base = free_base_port(1)
    server = LockstepServer(sim.plant, ServerConfig(base_port=base, duration_s=0.01, exchange_steps=2,
                                                    connect_timeout_s=5.0),
                            advance=sim.step, battery=sim.battery, sensors=sim.sensors)
    server.listen()
    outcome: list = []

    def client():
        with LockstepClient(0, base_port=base, connect_timeout_s=5.0, recv_timeout_s=5.0) as cl:
            outcome.append(cl.connect().sensor_feed)
            try:
                getattr(cl, method)()
            except LockstepClientError as err:
                outcome.append(str(err))
    th = threading.Thread(target=client, daemon=True)
    th.start()
    with pytest.raises(LockstepError, match="closed the connection"):
        server.run()                        # the client leaves without answering
    th.join(10)
    assert outcome[0] == feed
    assert len(outcome) == 2 and re.fullmatch(message, outcome[1]), outcome


def test_the_sensor_stream_leaves_the_wind_and_noise_streams_unchanged():
    state_fleet = dataclasses.replace(_fleet(feed="state"), noise=NoiseConfig(0.01, 0.02, 0.001, 0.003))
    wind_fleet = dataclasses.replace(state_fleet, wind=dataclasses.replace(state_fleet.wind, gust_std_mps=0.4))
    raw_fleet = dataclasses.replace(wind_fleet, sensors=SensorConfig(feed="raw"))
    a = FleetSimulation(wind_fleet, np.random.default_rng(7))
    b = FleetSimulation(raw_fleet, np.random.default_rng(7))
    assert a.sensors is None and b.sensors is not None
    for _ in range(50):
        np.testing.assert_array_equal(a.wind.sample(), b.wind.sample())
        na, nb = a.noise.apply(a.true_state()), b.noise.apply(b.true_state())
        np.testing.assert_array_equal(na.pos_w_m, nb.pos_w_m)
        np.testing.assert_array_equal(na.omega_b_rps, nb.omega_b_rps)
    # and the sensors draw from the third child of the run's generator
    third = np.random.default_rng(7).spawn(3)[2]
    ref = SensorSuite(raw_fleet.sensors, raw_fleet.n_vehicles, raw_fleet.exchange_dt_s, 9.81, GeoHome(), third)
    truth = b.true_state()
    ours, _ = b.sensors.sample(truth)
    theirs, _ = ref.sample(truth)
    np.testing.assert_array_equal(ours.accel_frd_mps2, theirs.accel_frd_mps2)
    np.testing.assert_array_equal(ours.gyro_frd_rps, theirs.gyro_frd_rps)


class _ChunkSock:
    """recv() hands out the given byte chunks one per call (what TCP may deliver)."""

    def __init__(self, chunks):
        self.chunks = list(chunks)

    def recv(self, n):
        return self.chunks.pop(0)


def _raw_bundles(exchanges: int = 61) -> list[bytes]:
    """Vehicle 0's raw bundles of the first exchanges (the last one carries the first GPS fix)."""
    fleet = _fleet(n=1)
    sim = FleetSimulation(fleet, np.random.default_rng(fleet.seed))
    enc, battery = RawBundleEncoder(1, GeoHome()), BatteryStatusFrames(sim.battery)
    out = []
    for k in range(exchanges):
        truth = sim.true_state()
        imu, fixes = sim.sensors.sample(truth)
        out.append(enc.encode(truth, imu, fixes, sim.sensors.specific_force_frd_mps2, [k],
                              battery.at_exchange(truth.time_us))[0])
        for _ in range(fleet.exchange_steps):
            sim.step(_commands(1, k), np.ones(1, dtype=bool))
    return out


def test_recv_raw_takes_coalesced_split_and_padded_streams_through_the_generic_parser():
    from contracts.lockstep_codec import heartbeat_frame
    from contracts.raw_bundle import decode_raw_bundle
    bundles = _raw_bundles()
    a, b, c = bundles[0], bundles[1], bundles[60]          # tick 0 (battery), tick 1, the first fix
    hb = heartbeat_frame(0, 1, 25, 0, 8)
    client = LockstepClient(0)
    client._sock = _ChunkSock([a, b + hb + c[:17], c[17:], a])
    ticks = [client.recv_raw() for _ in range(4)]
    for tick, data in zip(ticks, (a, b, c, a)):
        sensors, truth, extras = decode_raw_bundle(data, 0)
        assert (tick.sensors, tick.truth) == (sensors, truth)
        assert [f.payload for f in tick.extras] == [f.payload for f in extras]
    assert ticks[2].sensors.gps is not None and ticks[2].time_us == 120_000
    assert ticks[0].battery is not None and ticks[3].battery.time_us == 0
    # what is not a raw bundle is declined by the fast path and named by the generic one
    bad = bytearray(a)
    bad[20] ^= 0x01
    sensor_only = a[12 + a[1]:]                              # a bundle without its HIL_STATE_QUATERNION
    for data in (a[:-1], a + b, bytes(bad), sensor_only, b""):
        assert decode_raw_bundle(data, 0) is None
    client._sock = _ChunkSock([bytes(bad)])
    with pytest.raises(LockstepClientError, match="CRC mismatch"):
        client.recv_raw()
    client = LockstepClient(0)
    client._sock = _ChunkSock([sensor_only])
    with pytest.raises(LockstepClientError, match="^raw bundle is not HIL_STATE_QUATERNION ... HIL_SENSOR"):
        client.recv_raw()
