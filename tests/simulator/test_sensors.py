"""The simulator's raw sensors against physics: specific force at rest, tilted and accelerating,
the earth field rotated with the heading, the ISA pressure table, GPS delay and rate, the noise
statistics of the density / Gauss-Markov models, and seeded determinism."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from contracts.config_error import ConfigError
from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome
from contracts.raw_sensors import UPDATED_BARO, UPDATED_IMU, UPDATED_MAG
from contracts.rotation import euler_to_quat
from contracts.sensor_models import (BaroModel, GpsReceiverModel, MagModel, SensorConfig, TriadModel,
                                     parse_sensors)
from simulator.sensors import SensorSuite

G = 9.81
DT = 0.002
QUIET = TriadModel(0.0, 0.0, 1.0, 0.0)
EXACT = SensorConfig(feed="raw", gyro=QUIET, accel=QUIET, mag=MagModel(triad=QUIET), baro=BaroModel(noise_std_pa=0.0),
                     gps=GpsReceiverModel(horizontal_std_m=0.0, vertical_std_m=0.0, velocity_std_mps=0.0,
                                          horizontal_drift_std_m=0.0, vertical_drift_std_m=0.0))


def state(t_us, pos=(0, 0, 0), vel=(0, 0, 0), euler=(0, 0, 0), omega=(0, 0, 0), n=1):
    e = np.tile(np.asarray(euler, float), (n, 1))
    return FleetState(time_us=t_us, pos_w_m=np.tile(np.asarray(pos, float), (n, 1)),
                      vel_w_mps=np.tile(np.asarray(vel, float), (n, 1)), euler_rad=e, quat_wb=euler_to_quat(e),
                      omega_b_rps=np.tile(np.asarray(omega, float), (n, 1)), euler_rate_rps=np.zeros((n, 3)),
                      on_ground=np.zeros(n, bool))


def suite(cfg=EXACT, n=1, seed=1, home=GeoHome()):
    return SensorSuite(cfg, n, DT, G, home, np.random.default_rng(seed))


def test_at_rest_level_the_accelerometer_reads_minus_g_on_z_and_the_gyro_zero():
    imu, _ = suite().sample(state(0))
    np.testing.assert_allclose(imu.accel_frd_mps2[0], (0.0, 0.0, -G), atol=1e-12)
    np.testing.assert_allclose(imu.gyro_frd_rps[0], (0.0, 0.0, 0.0), atol=1e-12)


def test_tilted_at_rest_gravity_appears_on_the_body_axes():
    phi, theta = math.radians(30.0), math.radians(-20.0)
    s = suite()
    s.sample(state(0, euler=(phi, 0, 0)))
    imu, _ = s.sample(state(2000, euler=(phi, 0, 0)))
    # roll phi (right wing down in FRD terms): the reaction to gravity is (0, -g sin phi, -g cos phi) in FRD
    np.testing.assert_allclose(imu.accel_frd_mps2[0], (0.0, -G * math.sin(phi), -G * math.cos(phi)), atol=1e-12)
    imu, _ = suite().sample(state(0, euler=(0, theta, 0)))
    # W pitch theta about y (left): theta < 0 is nose up, and the reaction to gravity then has a forward part
    np.testing.assert_allclose(imu.accel_frd_mps2[0], (-G * math.sin(theta), 0.0, -G * math.cos(theta)), atol=1e-12)


def test_accelerating_up_and_forward_adds_to_the_specific_force():
    s = suite()
    s.sample(state(0, vel=(0, 0, 0)))
    imu, _ = s.sample(state(2000, vel=(2.0 * DT, 0, 3.0 * DT)))   # 2 m/s^2 north, 3 m/s^2 up, level, yaw 0
    np.testing.assert_allclose(imu.accel_frd_mps2[0], (2.0, 0.0, -(G + 3.0)), atol=1e-9)


def test_free_fall_reads_zero():
    s = suite()
    s.sample(state(0, vel=(0, 0, -1.0)))
    imu, _ = s.sample(state(2000, vel=(0, 0, -1.0 - G * DT), euler=(0.3, -0.2, 1.0)))
    np.testing.assert_allclose(imu.accel_frd_mps2[0], (0.0, 0.0, 0.0), atol=1e-9)


def test_the_gyro_reads_the_body_rate_in_frd():
    imu, _ = suite().sample(state(0, omega=(0.1, 0.2, 0.3)))
    np.testing.assert_allclose(imu.gyro_frd_rps[0], (0.1, -0.2, -0.3), atol=1e-12)


def test_the_earth_field_turns_with_the_heading():
    n_, e_, d_ = MagModel().field_ned_gauss
    imu, _ = suite().sample(state(0))
    np.testing.assert_allclose(imu.mag_frd_gauss[0], (n_, e_, d_), atol=1e-12)
    # W yaw +90 deg turns the nose from north to west: north is then on the right (FRD y), east behind
    imu, _ = suite().sample(state(0, euler=(0, 0, math.pi / 2)))
    np.testing.assert_allclose(imu.mag_frd_gauss[0], (-e_, n_, d_), atol=1e-12)
    # the field's magnitude is the model's whatever the attitude
    imu, _ = suite().sample(state(0, euler=(0.4, -0.7, 2.0)))
    assert np.linalg.norm(imu.mag_frd_gauss[0]) == pytest.approx(math.sqrt(n_ * n_ + e_ * e_ + d_ * d_), rel=1e-12)


@pytest.mark.parametrize("alt_m, pressure_pa, temp_degc", [
    # U.S. Standard Atmosphere 1976 / ISA table values
    (0.0, 101325.0, 15.0), (500.0, 95461.0, 11.75), (1000.0, 89876.0, 8.5), (2000.0, 79495.0, 2.0)])
def test_the_barometer_follows_the_standard_atmosphere(alt_m, pressure_pa, temp_degc):
    imu, _ = suite(home=GeoHome(alt_m=0.0)).sample(state(0, pos=(0, 0, alt_m)))
    assert imu.abs_pressure_hpa[0] * 100.0 == pytest.approx(pressure_pa, rel=2e-4)
    assert imu.temperature_degc[0] == pytest.approx(temp_degc, abs=1e-9)
    assert imu.pressure_alt_m[0] == pytest.approx(alt_m, abs=1e-6)


def test_home_altitude_and_height_add_up_in_the_pressure_altitude():
    imu, _ = suite(home=GeoHome(alt_m=488.0)).sample(state(0, pos=(0, 0, 12.0)))
    assert imu.pressure_alt_m[0] == pytest.approx(500.0, abs=1e-6)


def test_fields_updated_at_each_sensors_rate():
    s = suite()
    flags = [int(s.sample(state(k * 2000))[0].fields_updated[0]) for k in range(50)]
    assert all(f & UPDATED_IMU == UPDATED_IMU for f in flags)
    assert [k for k, f in enumerate(flags) if f & UPDATED_MAG] == list(range(0, 50, 5))      # 100 Hz
    assert [k for k, f in enumerate(flags) if f & UPDATED_BARO == UPDATED_BARO] == list(range(0, 50, 10))  # 50 Hz
    assert all(f & UPDATED_BARO in (0, UPDATED_BARO) for f in flags)


def test_gps_is_delivered_at_its_rate_and_delay_with_the_position_of_when_it_was_measured():
    s = suite()
    v = (3.0, -1.0, 0.5)     # W: north, west, up
    fixes = []
    for k in range(600):     # 1.2 s
        t = k * 2000
        fixes += s.sample(state(t, pos=tuple(x * t * 1e-6 for x in v), vel=v))[1]
    assert [f.measured_us for f in fixes] == [0, 200_000, 400_000, 600_000, 800_000, 1_000_000]
    assert all(f.time_us - f.measured_us == 120_000 for f in fixes)
    m_per_deg_lat = 6378137.0 * math.pi / 180.0
    home = GeoHome()
    for f in fixes:
        t = f.measured_us * 1e-6
        assert (f.lat_e7 * 1e-7 - home.lat_deg) * m_per_deg_lat == pytest.approx(v[0] * t, abs=0.01)
        east = (f.lon_e7 * 1e-7 - home.lon_deg) * m_per_deg_lat * math.cos(math.radians(home.lat_deg))
        assert east == pytest.approx(-v[1] * t, abs=0.01)
        assert f.alt_mm == round((home.alt_m + v[2] * t) * 1000)
        assert f.vel_ned_cmps == (300, 100, -50)
        assert f.fix_type == 6 and f.satellites == 16


def test_white_noise_and_turn_on_bias_have_the_model_statistics():
    n = 4000
    gyro = TriadModel(1.8665e-4, 0.0, 1000.0, 0.0087)
    cfg = dataclasses.replace(EXACT, gyro=gyro)
    s = suite(cfg, n=n, seed=7)
    a = s.sample(state(0, n=n))[0].gyro_frd_rps
    b = s.sample(state(2000, n=n))[0].gyro_frd_rps
    # white noise of density 1.8665e-4 sampled at 500 Hz: std 1.8665e-4 / sqrt(0.002) per sample
    white = 1.8665e-4 / math.sqrt(DT)
    assert np.std(b - a) == pytest.approx(math.sqrt(2.0) * white, rel=0.03)
    # turn-on bias N(0, 0.0087^2) per vehicle and axis, under the mean of two white draws
    assert np.std(0.5 * (a + b)) == pytest.approx(math.sqrt(0.0087 ** 2 + white ** 2 / 2.0), rel=0.03)


def test_the_bias_wanders_as_its_gauss_markov_model():
    n = 2000
    accel = TriadModel(0.0, 6.0e-3, 300.0, 0.0)
    s = suite(dataclasses.replace(EXACT, accel=accel), n=n, seed=3)
    for k in range(500):     # 1 s << tau: a random walk, variance sigma_b^2 t
        imu = s.sample(state(k * 2000, n=n))[0]
    drift = imu.accel_frd_mps2 - np.array([0.0, 0.0, -G])
    assert np.std(drift) == pytest.approx(6.0e-3 * math.sqrt(499 * DT), rel=0.05)


def test_the_same_seed_gives_the_same_sensors_and_another_seed_others():
    cfg = SensorConfig(feed="raw")
    runs = []
    for seed in (5, 5, 6):
        s = suite(cfg, n=3, seed=seed)
        out = [s.sample(state(k * 2000, pos=(0, 0, 1.0), n=3)) for k in range(120)]
        runs.append(np.concatenate([np.r_[i.accel_frd_mps2.ravel(), i.gyro_frd_rps.ravel(), i.mag_frd_gauss.ravel(),
                                          i.abs_pressure_hpa] for i, _ in out]))
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_the_sensors_section_is_checked_key_by_key():
    assert parse_sensors("s", None) == SensorConfig()
    c = parse_sensors("s", {"feed": "raw", "gps": {"delay_s": 0.1, "satellites": 9}, "mag": {"rate_hz": 50}})
    assert c.raw and c.gps.delay_s == 0.1 and c.gps.satellites == 9 and c.mag.rate_hz == 50.0
    for bad, words in [({"feed": "truth"}, "feed"), ({"gps": {"delay": 1}}, "unknown key 'delay'"),
                       ({"gyro": {"noise_density_rthz": -1}}, "gyro.noise_density_rthz"),
                       ({"baro": {"rate_hz": 0}}, "baro.rate_hz"), ({"gps": {"delay_s": 3}}, "gps.delay_s"),
                       ({"gps": {"satellites": 2.5}}, "satellites")]:
        with pytest.raises(ConfigError, match=words):
            parse_sensors("s", bad)
