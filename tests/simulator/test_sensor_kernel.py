"""The compiled sensor models and raw bundles against their numpy / struct oracles, bit for bit.

* ``SensorSuite`` (one ``sensor_kernel`` call per exchange) equals ``ReferenceSensorSuite`` (the
  numpy formulation, tests/simulator/sensors_reference.py), seeded alike, over thousands of
  exchanges of a fleet flying, tumbling and climbing (every magnetometer, barometer and GPS
  update inside), in every output array and every fix, with the same draws left in the stream.
* ``RawBundleEncoder`` (one ``raw_bundle_kernel`` call per exchange) equals the frame-by-frame
  struct encoder (tests/simulator/raw_bundle_reference.py) byte for byte over a recorded run with
  the bus relay and BATTERY_STATUS on and off, its free-wheel resends included, and the bundles
  parse with pymavlink.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav
from raw_bundle_reference import ReferenceRawBundleEncoder
from sensors_reference import ReferenceSensorSuite

from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome
from contracts.rotation import euler_to_quat
from contracts.sensor_models import GpsReceiverModel, SensorConfig
from simulator.raw_bundle_encoder import RawBundleEncoder
from simulator.sensors import SensorSuite

DT_S = 0.002
EXCHANGES = 3000          # 6 s: 600 magnetometer, 300 barometer and 30 GPS samples per vehicle
HOME = GeoHome(lat_deg=47.397742, lon_deg=8.545594, alt_m=488.0)


def _truths(n: int, exchanges: int, seed: int = 5):
    """A fleet flying smooth random paths: positions hundreds of metres out, climbing, rotating
    through large angles (signs of every component), with a vehicle at rest at the origin."""
    rng = np.random.default_rng(seed)
    amp, freq, phase = rng.uniform(1, 300, (3, n, 3)), rng.uniform(0.05, 2.0, (3, n, 3)), rng.uniform(0, 6, (3, n, 3))
    for k in range(exchanges):
        t = k * DT_S
        pos = amp[0] * np.sin(freq[0] * t + phase[0])
        vel = amp[0] * freq[0] * np.cos(freq[0] * t + phase[0]) * 0.01
        euler = np.sin(freq[1] * t + phase[1]) * np.array([1.2, 1.4, 3.1])
        omega = np.sin(freq[2] * t + phase[2]) * 2.0
        pos[0] = vel[0] = euler[0] = omega[0] = 0.0                     # vehicle 0 at rest, level
        yield FleetState(time_us=1000 * round(2 * k + (k > 100)), pos_w_m=pos, vel_w_mps=vel, euler_rad=euler,
                         quat_wb=euler_to_quat(euler), omega_b_rps=omega, euler_rate_rps=np.zeros((n, 3)),
                         on_ground=np.zeros(n, bool))


def _assert_same_sample(ours, theirs):
    (imu, fixes), (ref, ref_fixes) = ours, theirs
    assert imu.time_us == ref.time_us
    for f in dataclasses.fields(ref):
        if f.name != "time_us":
            a, b = getattr(imu, f.name), getattr(ref, f.name)
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), f.name
    assert fixes == ref_fixes


@pytest.mark.parametrize("n, cfg", [(4, SensorConfig(feed="raw")),
                                    (3, SensorConfig(feed="raw", gps=GpsReceiverModel(rate_hz=7.0, delay_s=0.05,
                                                                                      horizontal_std_m=2.5)))])
def test_the_compiled_sensors_equal_the_numpy_models_bit_for_bit(n, cfg):
    ours = SensorSuite(cfg, n, DT_S, 9.80665, HOME, np.random.default_rng(11))
    ref = ReferenceSensorSuite(cfg, n, DT_S, 9.80665, HOME, np.random.default_rng(11))
    counts = np.zeros(3, int)
    for truth in _truths(n, EXCHANGES):
        a, b = ours.sample(truth), ref.sample(truth)
        _assert_same_sample(a, b)
        assert ours.specific_force_frd_mps2.tobytes() == ref.specific_force_frd_mps2.tobytes()
        flags = int(b[0].fields_updated[0])
        counts += (bool(flags & 0x1C0), bool(flags & 0x200), bool(b[1]))
    assert ours._rng.standard_normal() == ref._rng.standard_normal()      # the same draws taken
    assert counts[0] >= EXCHANGES // 5 and counts[1] >= EXCHANGES // 10 and counts[2] >= 20   # not vacuous


def test_the_compiled_raw_bundles_equal_the_struct_encoder_byte_for_byte():
    n = 3
    ours_s = SensorSuite(SensorConfig(feed="raw"), n, DT_S, 9.80665, HOME, np.random.default_rng(2))
    enc, ref = RawBundleEncoder(n, HOME, first_sysid=4), ReferenceRawBundleEncoder(n, HOME, first_sysid=4)
    enc.seqs[:] = ref.seqs[:] = (250, 3, 128)
    rng = np.random.default_rng(3)
    parsers = [mav.MAVLink(None) for _ in range(n)]
    gps = 0
    for k, truth in enumerate(_truths(n, 1500)):
        if k == 750:   # fast: the integer fields clip, the quaternion signs flip (no GPS sample measured here)
            truth = dataclasses.replace(truth, vel_w_mps=truth.vel_w_mps * 1e4, quat_wb=-truth.quat_wb)
        imu, fixes = ours_s.sample(truth)
        relay = rng.integers(0, 1 << 24, n).tolist() if k % 3 else None
        battery = rng.integers(0, 256, (n, 54), dtype=np.uint8) if k % 50 == 0 else None
        if k % 7 == 0:
            battery = None if battery is None else np.zeros((n, 54), np.uint8)      # all-zero payload: 1 byte sent
        args = (truth, imu, fixes, ours_s.specific_force_frd_mps2, relay, battery)
        got, want = enc.encode(*args), ref.encode(*args)
        assert got == want, k
        for i in range(n):
            msgs = parsers[i].parse_buffer(got[i])
            assert msgs[-1].get_type() == "HIL_SENSOR" and msgs[0].get_type() == "HIL_STATE_QUATERNION"
            assert all(m.get_srcSystem() == 4 + i for m in msgs)
        if k % 11 == 0:
            for i in range(n):
                assert enc.resend(i) == ref.resend(i)
        gps += len(fixes)
        np.testing.assert_array_equal(enc.seqs, ref.seqs)
    assert gps == 15 * n      # 3 s of 5 Hz fixes
