"""Third-party clients against one real vehicle (hexa-sim + hexa-autopilot --ground, rigid plant
resting on its ground), each checked against what the vehicle itself sends: a pymavlink listener
on the GCS link's telemetry port keeps every message (the vehicle sends each telemetry message to
both links at the same moment, so a client's value must be one the listener saw).

(b) MAVProxy 1.8.70 (stdin-driven, as in test_signing_live.py; exit, then terminate, then kill):
    reads the vehicle's mission and rally plans with `wp list` / `rally list`, and loads QGC WPL
    110 files with `wp load` / `rally load` (its rally module reads that format and the legacy
    "RALLY lat lon alt ..." one; the WPL one is used: pymavlink 2.4.50 scales the legacy file's
    altitude by 1000).
(a) MAVSDK 4.1 (the wheel's embedded library, no mavsdk_server) on the API link: position, home,
    GPS info, battery, flight mode, armed and in-air state at rest, then armed and taken off.
Tests run in file order on the one vehicle.
"""
from __future__ import annotations

import math
import os
import re
import threading
import time
from pathlib import Path

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from gcs.link import GcsLink, Session, drive  # noqa: E402
from gcs.mission_client import MissionClient  # noqa: E402
from mavproxy_driver import MavProxy as MavProxyDriver  # noqa: E402
from gcs_harness import start_vehicle, stop_vehicle, wait_for  # noqa: E402

LAT0, LON0 = 47.397742, 8.545594
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT
#: QGC WPL 110: seq current frame command p1 p2 p3 p4 lat lon alt autocontinue
WP_ROWS = [
    (0, 1, REL, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 47.3977420, 8.5455940, 3.000, 1),
    (1, 0, REL, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 47.3977611, 8.5456133, 3.250, 1),
    (2, 0, REL, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 47.3977509, 8.5456287, 2.875, 1),
    (3, 0, REL, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 47.3977509, 8.5456287, 0.000, 1),
]
RALLY_ROWS = [
    (0, 0, REL, M.MAV_CMD_NAV_RALLY_POINT, 0, 0, 0, 0, 47.3978523, 8.5454817, 10.125, 0),
    (1, 0, REL, M.MAV_CMD_NAV_RALLY_POINT, 0, 0, 0, 0, 47.3976287, 8.5457391, 12.500, 0),
]
TYPES = {"wp": (M.MAV_MISSION_TYPE_MISSION, WP_ROWS), "rally": (M.MAV_MISSION_TYPE_RALLY, RALLY_ROWS)}
DEG_TOL = 1.001e-7          # the wire's 1e-7 deg (MAVProxy's upload truncates: int(x * 1e7))
ALT_TOL = 1e-3              # mm
#: a client's value sampled at t is one the GCS link carried within this long before t [s]
#: (MAVSDK's and the listener's threads are starved on a loaded machine)
LOOKBACK_S = 4.0
#: MAVProxy's `wp list` / `rally list` line: command frame x y z p1.. cur auto (mission_item_protocol)
LIST_LINE = re.compile(r"(?<![\d.])(\d+) (\d+) (-?\d+\.\d{10}) (-?\d+\.\d{10}) (-?\d+\.\d+) p1=")

def _wpl(rows) -> str:
    return "QGC WPL 110\n" + "".join("\t".join(f"{v:.7f}" if k in (8, 9) else f"{v:.3f}" if k == 10 else str(v)
                                               for k, v in enumerate(r)) + "\n" for r in rows)


def _items(rows, mission_type):
    """The file's rows as MISSION_ITEM_INT (what a careful client sends: rounded to 1e-7 deg)."""
    return [M.MAVLink_mission_item_int_message(1, 1, r[0], r[2], r[3], r[1], r[11], *map(float, r[4:8]),
                                               int(round(r[8] * 1e7)), int(round(r[9] * 1e7)), float(r[10]),
                                               mission_type) for r in rows]


# ----------------------------------------------------------------------------- fixtures

class Listener:
    """pymavlink on the GCS link's telemetry port (the vehicle's default destination), in the
    background; keeps (arrival time, message) of everything from system 1, component 1."""

    def __init__(self, port: int) -> None:
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=191)
        self.log: list[tuple[float, object]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.m.recv_match(blocking=True, timeout=0.05)
            except OSError:
                return
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if (msg.get_srcSystem(), msg.get_srcComponent()) == (1, 1):
                with self._lock:
                    self.log.append((time.monotonic(), msg))

    def since(self, kind: str, t0: float, t1: float = math.inf) -> list:
        with self._lock:
            return [m for t, m in self.log if t0 <= t <= t1 and m.get_type() == kind]

    def caught_up(self, t: float, timeout_s: float = 5.0) -> None:
        """Wait until the listener has read a message that arrived after ``t`` (+ 0.2 s): all the
        vehicle sent before ``t`` is in the log then (one socket, loopback keeps the order)."""
        def later() -> bool:
            with self._lock:
                return bool(self.log) and self.log[-1][0] > t + 0.2
        wait_for(later, timeout_s, "the GCS-link listener to catch up")

    def command(self, cmd: int, *params: float, timeout_s: float = 3.0):
        """COMMAND_LONG from the listener's socket (it answers the vehicle's GCS port); the ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        t0 = time.monotonic()
        for k in range(5):
            self.m.mav.command_long_send(1, 1, cmd, k, *p)
            end = time.monotonic() + timeout_s / 5
            while time.monotonic() < end:
                acks = [a for a in self.since("COMMAND_ACK", t0) if a.command == cmd]
                if acks:
                    return acks[-1]
                time.sleep(0.02)
        return None

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        self.m.close()


class MavProxy(MavProxyDriver):
    """MAVProxy with the wp and rally modules; ``listed`` reads `wp list` / `rally list` lines."""

    def __init__(self, tmp: Path, port: int) -> None:
        super().__init__(tmp, port, "wp,rally")

    def listed(self, n: int, timeout_s: float) -> list[tuple]:
        """The next ``n`` item lines of a `wp list` / `rally list`: (command, frame, lat, lon, alt)."""
        out = []
        for _ in range(n):
            m = self.expect(LIST_LINE.pattern, timeout_s)
            out.append((int(m[1]), int(m[2]), float(m[3]), float(m[4]), float(m[5])))
        return out


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    d = tmp_path_factory.mktemp("third_party")
    # on the state feed: the checks at rest hold positions to the millimetre (the flight noise's 2 mm;
    # on the raw feed the resting estimate wanders by centimetres, the barometer's height noise)
    v = start_vehicle(d, "fleet_flight.yaml", "paper_helix_fleet.yaml", state_feed=True)
    lis = None
    try:
        lis = Listener(v.telemetry_port)

        def up() -> bool:
            assert all(p.poll() is None for p in v.procs), (d / "autopilot.log").read_text()[-3000:]
            return bool(lis.since("HOME_POSITION", 0.0)) and bool(lis.since("GLOBAL_POSITION_INT", 0.0))
        wait_for(up, 60, "the vehicle's position telemetry on its GCS link")
        yield v, lis, d
    finally:
        if lis is not None:
            lis.close()
        stop_vehicle(v)


@pytest.fixture(scope="module")
def mavproxy(vehicle):
    v, _, d = vehicle
    mp = MavProxy(d, v.gcs_port)
    try:
        mp.expect("online system 1", 20)
        yield mp
    finally:
        mp.close()
        assert mp.p.poll() is not None, "MAVProxy still running after close"


def _transfer(v, start_fn, limit_s: float = 15.0):
    c = MissionClient(1)
    with GcsLink([1], gcs_port_base=v.gcs_port) as link:
        r = drive(link, [Session(1, c, lambda now: start_fn(c, now))], limit_s).get(1)
    assert r is not None, "hexa-gcs mission transfer did not finish"
    return r


def _points_match(got, rows) -> None:
    """(command, frame, lat, lon, alt) per row, lat/lon to 1e-7 deg, alt to mm."""
    assert len(got) == len(rows), (got, rows)
    for g, r in zip(got, rows):
        assert (g[0], g[1]) == (r[3], r[2]), (g, r)
        assert abs(g[2] - r[8]) <= DEG_TOL and abs(g[3] - r[9]) <= DEG_TOL, (g, r)
        assert abs(g[4] - r[10]) <= ALT_TOL, (g, r)


def _stored(v, mission_type) -> list[tuple]:
    r = _transfer(v, lambda c, now: c.start_download(now, mission_type))
    assert r.ok, r
    return [(it.command, it.frame, it.x * 1e-7, it.y * 1e-7, float(it.z)) for it in r.items]


# ----------------------------------------------------------------------------- (b) MAVProxy

def test_mavproxy_lists_the_vehicles_mission_and_rally_plans(vehicle, mavproxy, tmp_path):
    """The plans of the two files uploaded (hexa-gcs, as pymavlink's own WPL reader parses them)
    and read back by MAVProxy's `wp list` / `rally list`."""
    v, _, _ = vehicle
    from pymavlink import mavwp
    for name, (mtype, rows) in TYPES.items():
        f = tmp_path / f"{name}.txt"
        f.write_text(_wpl(rows))
        loader = mavwp.MissionItemProtocol_Rally() if name == "rally" else mavwp.MAVWPLoader()
        assert loader.load(str(f)) == len(rows)          # MAVProxy's parser reads the file as written
        assert [(w.command, w.frame) for w in loader.wpoints] == [(r[3], r[2]) for r in rows]
        r = _transfer(v, lambda c, now, rows=rows, mtype=mtype: c.start_upload(_items(rows, mtype), now, mtype))
        assert r.ok, r
        mavproxy.send(f"{name} list")
        mavproxy.expect(rf"Requesting {len(rows)} (waypoints|rally items)", 10)
        _points_match(mavproxy.listed(len(rows), 10), rows)
        _points_match(_stored(v, mtype), rows)


@pytest.mark.parametrize("name", ["wp", "rally"])
def test_mavproxy_loads_waypoint_and_rally_files_into_the_vehicle(vehicle, mavproxy, tmp_path, name):
    """`wp load FILE` / `rally load FILE` (QGC WPL 110): the vehicle's stored plan is the file's points."""
    v, _, _ = vehicle
    mtype, rows = TYPES[name]
    assert _transfer(v, lambda c, now: c.start_clear(now, mtype)).ok
    f = tmp_path / f"{name}.txt"
    f.write_text(_wpl(rows))
    mavproxy.send(f"{name} load {f}")
    mavproxy.expect(rf"Loaded {len(rows)} (waypoints|rally items) from", 10)
    ack = mavproxy.expect(r"Got MISSION_ACK: TYPE_(MISSION|RALLY): (\w+)", 10)
    assert ack[2] == "ACCEPTED", f"the vehicle answered MAVProxy's upload with {ack[2]}:\n" + "".join(
        mavproxy.lines[-10:])
    _points_match(_stored(v, mtype), rows)


# ----------------------------------------------------------------------------- (a) MAVSDK

@pytest.fixture(scope="module")
def mavsdk_system(vehicle):
    pytest.importorskip("mavsdk")
    from mavsdk import ComponentType, Configuration, Mavsdk
    v, _, _ = vehicle
    drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        drone.add_any_connection(f"udpin://127.0.0.1:{v.api_remote_port}")
        system = None
        t0 = time.monotonic()
        while system is None and time.monotonic() - t0 < 20:
            system = drone.first_autopilot(1.0)
        assert system is not None, "MAVSDK found no autopilot on the API link within 20 s"
        yield system
    finally:
        drone.destroy()


def _telemetry(system):
    from mavsdk.plugins.telemetry.telemetry import Telemetry
    return Telemetry(system)


def _wait_mavsdk_ready(tel, timeout_s: float = 15.0) -> None:
    from mavsdk.plugins.telemetry.telemetry import LandedState

    def ready() -> bool:
        p, h, g = tel.position(), tel.home(), tel.gps_info()
        return (not math.isnan(p.latitude_deg) and not math.isnan(h.latitude_deg) and g.num_satellites > 0
                and LandedState(int(tel.landed_state())) != LandedState.UNKNOWN
                and tel.health().is_gyrometer_calibration_ok)      # SYS_STATUS has been processed
    wait_for(ready, timeout_s, "MAVSDK's position, home, GPS, landed state and SYS_STATUS", poll_s=0.1)


def _match_position(p, lis: Listener, t: float) -> None:
    """MAVSDK's Position is one GLOBAL_POSITION_INT the GCS link carried (lat/lon exact, alt float32)."""
    lis.caught_up(t)
    cands = lis.since("GLOBAL_POSITION_INT", t - LOOKBACK_S)
    assert cands, "no GLOBAL_POSITION_INT on the GCS link"
    ok = [m for m in cands if m.lat * 1e-7 == pytest.approx(p.latitude_deg, abs=1e-12)
          and m.lon * 1e-7 == pytest.approx(p.longitude_deg, abs=1e-12)
          and abs(m.alt * 1e-3 - p.absolute_altitude_m) <= 1e-4
          and abs(m.relative_alt * 1e-3 - p.relative_altitude_m) <= 1e-4]
    assert ok, f"MAVSDK position {p} is none of the GCS link's {[(m.lat, m.lon, m.alt, m.relative_alt) for m in cands]}"


def _match_home(h, lis: Listener, t: float) -> None:
    lis.caught_up(t)
    cands = lis.since("HOME_POSITION", t - LOOKBACK_S - 2.0)
    assert cands, "no HOME_POSITION on the GCS link (0.5 Hz)"
    ok = [m for m in cands if m.latitude * 1e-7 == pytest.approx(h.latitude_deg, abs=1e-12)
          and m.longitude * 1e-7 == pytest.approx(h.longitude_deg, abs=1e-12)
          and abs(m.altitude * 1e-3 - h.absolute_altitude_m) <= 1e-4
          and (m.x, m.y, m.z) == pytest.approx((h.local_north_m, h.local_east_m, h.local_down_m), abs=1e-6)]
    assert ok, f"MAVSDK home {h} is none of the GCS link's HOME_POSITION {cands}"
    assert h.relative_altitude_m == 0.0


def _px4_auto_sub_mode(hb) -> int:
    """PX4 layout: custom_mode = main << 16 | sub << 24; AUTO (4) sub modes 1..6 are MAVSDK's
    FlightMode READY, TAKEOFF, HOLD, MISSION, RETURN_TO_LAUNCH, LAND (same numbers)."""
    assert (hb.custom_mode >> 16) & 0xFF == 4, f"main mode {(hb.custom_mode >> 16) & 0xFF}, not AUTO"
    return hb.custom_mode >> 24


def _check_state(tel, lis: Listener, t: float) -> None:
    from mavsdk.plugins.telemetry.telemetry import FlightMode, LandedState
    lis.caught_up(t)
    hbs = lis.since("HEARTBEAT", t - LOOKBACK_S)
    ess = lis.since("EXTENDED_SYS_STATE", t - LOOKBACK_S)
    assert hbs and ess
    assert FlightMode(int(tel.flight_mode())).value in {_px4_auto_sub_mode(hb) for hb in hbs}
    assert tel.armed() in {bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) for hb in hbs}
    landed = {m.landed_state for m in ess}
    assert LandedState(int(tel.landed_state())).value in landed
    in_air = {s in (M.MAV_LANDED_STATE_IN_AIR, M.MAV_LANDED_STATE_TAKEOFF, M.MAV_LANDED_STATE_LANDING) for s in landed}
    assert tel.in_air() in in_air


def test_mavsdk_at_rest_agrees_with_the_gcs_link(vehicle, mavsdk_system):
    from mavsdk.plugins.telemetry.telemetry import FixType
    _, lis, _ = vehicle
    tel = _telemetry(mavsdk_system)
    _wait_mavsdk_ready(tel)
    for _ in range(4):
        t = time.monotonic()
        _match_position(tel.position(), lis, t)
        _match_home(tel.home(), lis, t)
        g = tel.gps_info()
        lis.caught_up(t)
        raws = lis.since("GPS_RAW_INT", t - LOOKBACK_S)
        assert (g.num_satellites, FixType(int(g.fix_type)).value) in {(m.satellites_visible, m.fix_type) for m in raws}
        _check_state(tel, lis, t)
        time.sleep(0.3)                   # samples spread over more than one telemetry pass
    assert tel.armed() is False and tel.in_air() is False
    # the scenario rests the vehicle at (0, 0.5, 0) W: 0.5 m West of the origin (home 47.397742, 8.545594)
    p = tel.position()
    assert p.latitude_deg == pytest.approx(LAT0, abs=2e-7)
    assert p.longitude_deg == pytest.approx(LON0 - math.degrees(0.5 / (6378137.0 * math.cos(math.radians(LAT0)))),
                                            abs=2e-7)
    assert abs(p.relative_altitude_m) < 0.02


def test_mavsdk_battery_is_what_the_vehicle_sends(vehicle, mavsdk_system):
    """With BATTERY_STATUS (a plant with a pack) MAVSDK's Battery is that message; without it
    MAVSDK 4.1 falls back to SYS_STATUS, which must then say "no battery" (UINT16_MAX, -1)."""
    _, lis, _ = vehicle
    tel = _telemetry(mavsdk_system)
    _wait_mavsdk_ready(tel)
    t_ready = time.monotonic()

    def settled() -> bool:            # a SYS_STATUS, and with a pack a BATTERY_STATUS (1 Hz), since then
        s = lis.since("SYS_STATUS", t_ready)
        pack = bool(s and s[-1].onboard_control_sensors_present & M.MAV_SYS_STATUS_SENSOR_BATTERY)
        return bool(s) and (not pack or bool(lis.since("BATTERY_STATUS", t_ready)))
    wait_for(settled, 5, "a SYS_STATUS (and with a pack a BATTERY_STATUS) after MAVSDK was ready")
    t = time.monotonic()
    b = tel.battery()
    lis.caught_up(t)
    statuses = lis.since("BATTERY_STATUS", t - LOOKBACK_S)
    sys_status = lis.since("SYS_STATUS", t - LOOKBACK_S)
    assert sys_status, "no SYS_STATUS on the GCS link"
    has_pack = bool(sys_status[-1].onboard_control_sensors_present & M.MAV_SYS_STATUS_SENSOR_BATTERY)
    if statuses or has_pack:
        assert statuses, "SYS_STATUS says a battery is present but no BATTERY_STATUS is sent"

        def volts(m) -> float:
            cells = [c for c in m.voltages[:next((k for k, c in enumerate(m.voltages) if c == 65535), 10)]]
            return sum(cells) * 1e-3
        ok = [m for m in statuses
              if abs(volts(m) - b.voltage_v) <= 2e-3
              and b.remaining_percent == pytest.approx(m.battery_remaining, abs=1e-6)
              and (math.isnan(b.current_battery_a) if m.current_battery == -1
                   else abs(m.current_battery * 1e-2 - b.current_battery_a) <= 1e-4)
              and (math.isnan(b.capacity_consumed_ah) if m.current_consumed == -1
                   else abs(m.current_consumed * 1e-3 - b.capacity_consumed_ah) <= 1e-6)
              and b.id == m.id]
        assert ok, f"MAVSDK battery {b} is none of the vehicle's BATTERY_STATUS {statuses}"
        s = sys_status[-1]
        assert has_pack and s.voltage_battery != 65535 and 0 <= s.battery_remaining <= 100, s
        assert 0.0 < b.voltage_v < 100.0 and 0.0 <= b.remaining_percent <= 100.0
    else:
        for s in sys_status:            # no pack: "not sent" in SYS_STATUS's own terms
            assert (s.voltage_battery, s.current_battery, s.battery_remaining) == (65535, -1, -1), s
        # MAVSDK 4.1 takes SYS_STATUS's voltage without testing UINT16_MAX: 65.535 V, -1 %
        assert math.isnan(b.voltage_v) or b.voltage_v == pytest.approx(65.535, abs=1e-3), b
        assert math.isnan(b.remaining_percent) or b.remaining_percent == -1.0, b


def test_mavsdk_armed_and_in_air_after_take_off_agree_with_the_gcs_link(vehicle, mavsdk_system):
    """Armed (a plan is loaded: the mission of the MAVProxy test) and a NAV_TAKEOFF to 1 m:
    MAVSDK's armed, in-air, mode, position and the home set at arming follow the GCS link."""
    v, lis, _ = vehicle
    tel = _telemetry(mavsdk_system)
    _wait_mavsdk_ready(tel)
    mission = _transfer(v, lambda c, now: c.start_download(now, M.MAV_MISSION_TYPE_MISSION))
    if not mission.items:
        assert _transfer(v, lambda c, now: c.start_upload(_items(WP_ROWS, 0), now, 0)).ok
    # an accepted ARM then DISARM sent at once leave the vehicle disarmed (the ground link sees
    # the accepted arm before the flight loop applies it: the disarm is not ACKed as a no-op)
    for arm in (1.0, 0.0):
        ack = lis.command(M.MAV_CMD_COMPONENT_ARM_DISARM, arm)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, (arm, ack)
    t_disarm = time.monotonic()
    wait_for(lambda: any(not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
                         for hb in lis.since("HEARTBEAT", t_disarm + 1.2)), 10, "a disarmed HEARTBEAT after the disarm")
    # MAVSDK's pattern: action.arm(), then action.takeoff() at once
    ack = lis.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
    ack = lis.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 1.0)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
    wait_for(lambda: any(m.landed_state == M.MAV_LANDED_STATE_IN_AIR
                         for m in lis.since("EXTENDED_SYS_STATE", time.monotonic() - 1.5)), 15,
             "EXTENDED_SYS_STATE IN_AIR on the GCS link")
    wait_for(lambda: tel.in_air() and tel.armed(), 5, "MAVSDK in air and armed")
    for _ in range(3):
        t = time.monotonic()
        _check_state(tel, lis, t)
        _match_position(tel.position(), lis, t)
        _match_home(tel.home(), lis, t)
        time.sleep(0.3)                   # samples spread over more than one telemetry pass
    assert tel.position().relative_altitude_m > 0.2
