"""The raw feed's navigator and land detector (autopilot/estimation/navigator.py,
land_detector.py) against the plant's truth: noise-free sensors from the simulator's own models
(simulator/sensors.py), decoded as the wire carries them (contracts/raw_bundle.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.estimation.estimator_params import EstimatorParams
from autopilot.estimation.land_detector import LandDetector
from autopilot.estimation.navigator import Navigator, heading_from_mag, tilt_from_specific_force
from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome
from contracts.raw_bundle import sensors_as_received
from contracts.rotation import euler_to_quat, quat_to_rotmat
from contracts.sensor_models import BaroModel, GpsReceiverModel, MagModel, SensorConfig, TriadModel
from simulator.sensors import SensorSuite

G = 9.81
QUIET = TriadModel(1e-12, 1e-15, 1000.0, 0.0)
NOISE_FREE = SensorConfig(feed="raw", gyro=QUIET, accel=QUIET, mag=MagModel(triad=QUIET), baro=BaroModel(noise_std_pa=1e-9),
                          gps=GpsReceiverModel(horizontal_std_m=1e-9, vertical_std_m=1e-9, velocity_std_mps=1e-9,
                                               horizontal_drift_std_m=0.0, vertical_drift_std_m=0.0))


def _state(k: int, pos, euler, omega=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0)) -> FleetState:
    e = np.array([euler], dtype=float)
    return FleetState(time_us=2000 * k, pos_w_m=np.array([pos], float), vel_w_mps=np.array([vel], float), euler_rad=e,
                      quat_wb=euler_to_quat(e), omega_b_rps=np.array([omega], float),
                      euler_rate_rps=np.zeros((1, 3)), on_ground=np.array([True]))


def _navigator() -> tuple[SensorSuite, Navigator]:
    suite = SensorSuite(NOISE_FREE, 1, 0.002, G, GeoHome(), np.random.default_rng(3))
    nav = Navigator(EstimatorParams(gravity_mps2=G, earth_field_ned_gauss=NOISE_FREE.mag.field_ned_gauss), GeoHome(),
                    0.002, compiled=False)
    return suite, nav


@pytest.mark.parametrize("euler_deg", [(0.0, 0.0, 0.0), (5.0, -3.0, 30.0), (-2.0, 4.0, -120.0)])
def test_alignment_at_rest_recovers_the_true_pose(euler_deg):
    """At rest the navigator waits for the first GPS fix (120 ms, the receiver's delay), then its
    pose is the truth: tilt from the specific force, yaw from the magnetometer, position from GPS
    (the GPS position carries MAVLink's 1e-7 degree rounding, about a centimetre)."""
    suite, nav = _navigator()
    euler = tuple(math.radians(a) for a in euler_deg)
    pos = (3.0, -2.0, 0.0)
    aligned_at = None
    for k in range(100):
        s = sensors_as_received(*suite.sample(_state(k, pos, euler)))[0]
        if nav.update(s) and aligned_at is None:
            aligned_at = s.time_us
    assert aligned_at == 120_000
    m = nav.pose()
    assert np.allclose(m.euler_rad, euler, atol=1e-4)
    assert np.allclose(m.pos_w_m, pos, atol=0.015)
    assert np.allclose(m.vel_w_mps, 0.0, atol=1e-3)
    assert nav.on_ground(m)


def test_body_rates_and_yaw_follow_a_turn_in_the_controllers_frames():
    """A turn at a constant 0.3 rad/s about W's z (up: counter-clockwise seen from above): the
    pose's body rate is that rate in FLU and its yaw grows with it (frames W / FLU, as the state
    feed delivers them)."""
    suite, nav = _navigator()
    rate = 0.3
    yaw = 0.2
    for k in range(260):
        turning = k >= 100
        if turning:
            yaw += rate * 0.002
        s = sensors_as_received(*suite.sample(_state(k, (0.0, 0.0, 0.0), (0.0, 0.0, yaw),
                                                     (0.0, 0.0, rate if turning else 0.0))))[0]
        nav.update(s)
    m = nav.pose()
    # the gyro minus the filter's gyro-bias estimate (a few 1e-4 rad/s after the turn)
    assert m.omega_b_rps == pytest.approx((0.0, 0.0, rate), abs=1e-3)
    assert m.euler_rad[2] == pytest.approx(yaw, abs=2e-3)


def test_tilt_and_heading_formulas_against_rotation_matrices():
    """The alignment's closed forms against contracts/rotation.py: the specific force at rest is
    -R^T g and the magnetometer reads R^T B (FRD / NED, R = FLIP R_wb FLIP)."""
    rng = np.random.default_rng(0)
    flip = np.diag([1.0, -1.0, -1.0])
    b_ned = np.array([0.2146, 0.0109, 0.4292])
    for _ in range(20):
        roll, pitch, yaw = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-3.0, 3.0)
        r_wb = quat_to_rotmat(euler_to_quat(np.array([roll, -pitch, -yaw])))   # B in W for NED angles
        r_ned = flip @ r_wb @ flip
        f = -r_ned.T @ np.array([0.0, 0.0, G])
        m = r_ned.T @ b_ned
        r, p = tilt_from_specific_force(*f)
        assert (r, p) == pytest.approx((roll, pitch), abs=1e-12)
        decl = math.atan2(b_ned[1], b_ned[0])
        assert math.remainder(heading_from_mag(r, p, *m, decl) - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


def test_land_detector_needs_the_ground_band_rest_and_its_trigger_time():
    d = LandDetector(dt_s=0.002)
    d.reset(1.0)
    assert d.update(1.1, (0.0, 0.0, 0.0))          # on the ground at 1 m
    assert not d.update(1.2, (0.0, 0.0, 0.0))      # above the 0.15 m band: in the air at once
    assert not d.update(1.1, (0.0, 0.0, -0.2))     # back low, still sinking at a touchdown speed
    for _ in range(149):                           # 0.298 s at rest: not yet
        assert not d.update(1.05, (0.1, 0.1, 0.05))
    assert d.update(1.05, (0.1, 0.1, 0.05))        # 0.3 s: landed
    assert not d.update(1.05, (0.6, 0.0, 0.0))     # sliding at 0.6 m/s is not a rest


def test_land_detector_holds_a_disarmed_vehicle_landed():
    """Disarmed (rotors stopped) a vehicle rests whatever its estimate says: a resting estimate's
    vertical speed passing 0.1 m/s while the filter converges must not put it in the air (the
    ground station's arming check then takes it for airborne); armed and landed, a resting
    estimate keeps contact up to 0.25 m/s."""
    d = LandDetector(dt_s=0.002)
    d.reset(0.0)
    assert d.update(0.01, (0.0, 0.0, 0.12), armed=False)
    assert d.update(0.5, (0.0, 0.0, 0.0), armed=False)
    assert d.update(0.01, (0.0, 0.0, 0.0))               # armed at rest: still landed (contact held)
    assert d.update(0.01, (0.0, 0.0, 0.12))              # landed: up to PX4's LNDMC_Z_VEL_MAX 0.25 m/s
    assert not d.update(0.01, (0.0, 0.0, 0.3))           # faster: in the air at once
    assert not d.update(0.01, (0.0, 0.0, 0.12))          # not landed: entering needs under 0.1 m/s


def test_a_vehicle_spawned_aloft_is_refused_on_the_raw_feed_in_one_line():
    """The navigator aligns at rest on the ground: a raw-feed vehicle spawned in the air gets a
    one-line ConfigError naming it (the state feed flies it)."""
    from pathlib import Path

    import yaml

    from autopilot.vehicle_setup import build_navigator
    from contracts.config_error import ConfigError
    from contracts.scenario import parse_scenario

    missions = Path(__file__).resolve().parents[2] / "missions"
    d = yaml.safe_load((missions / "scenarios" / "fleet_flight.yaml").read_text())
    d["mission"] = str(missions / "plans" / "paper_helix_fleet.yaml")
    d["vehicles"][2]["position_m"] = [0.0, 3.0, 1.5]
    sc = parse_scenario(d, "f.yaml")
    assert build_navigator(sc, 0, GeoHome()).aligned is False          # on the ground: built
    with pytest.raises(ConfigError, match=r"^f.yaml: sensors.feed raw: vehicles\[2\] spawns 1.5 m up"):
        build_navigator(sc, 2, GeoHome())
