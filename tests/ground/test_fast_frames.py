"""The ground link's own frame packer (autopilot/ground/fast_frames.py) against pymavlink: for
every message the link streams, from several snapshots, its frame is byte for byte
``msg.pack(mav)`` of the pymavlink message ``messages()`` builds, for the same sequence number,
system and component id (unsigned and signed), and pymavlink parses it back to the same fields."""
from __future__ import annotations

import math

import pytest

from autopilot.estimation.navigator import EstimatorStatus
from autopilot.mission.nav_plan import GeoHome
from autopilot.ground import fast_frames as F
from autopilot.ground.mission_protocol import MissionServer
from autopilot.ground.telemetry import GpsModel, LinkFigures, Snapshot, fields, messages
from contracts.battery_state import BatteryState
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.modes import FlightMode
from contracts.ground.signing import SigningClock, pack_signed, sign_with
from contracts.ground.telemetry_rates import DEFAULT_INTERVALS_S
from contracts.raw_sensors import GpsFix

ORIGIN = GeoHome(47.397742, 8.545594, 488.0)
KEY = bytes(range(32))


def _snap(**kw) -> Snapshot:
    base = dict(time_us=12_345_678, pos_w_m=(1.0, 2.0, 3.0), vel_w_mps=(0.1, 0.2, 0.3),
                euler_rad=(0.01, 0.02, 0.03), omega_b_rps=(0.1, 0.2, 0.3), on_ground=False, armed=False,
                mode=FlightMode.READY, mission_t_s=0.0, margin_frac=(1.0, 1.0, 1.0), error_m=(0.0, 0.0, 0.0),
                events=(0, 0, 0), bus_tx=0, bus_rx=0, ticks=0, violations=(0, 0, 0), flying_mission=False)
    base.update(kw)
    return Snapshot(**base)


SNAPSHOTS = {
    "resting": _snap(on_ground=True, vel_w_mps=(0.0, 0.0, 0.0), euler_rad=(0.0, 0.0, 0.0),
                     omega_b_rps=(0.0, 0.0, 0.0), pos_w_m=(0.0, 0.5, 0.0)),
    "armed_mission": _snap(armed=True, mode=FlightMode.MISSION, flying_mission=True, mission_t_s=12.5,
                           margin_frac=(0.7, -0.2, 0.95), error_m=(0.01, -0.03, 0.002), events=(17, 4, 99),
                           bus_tx=12345, bus_rx=12001, ticks=2_000_000, violations=(0, 3, 0),
                           home_w_m=(0.0, 0.5, 0.0), throttle_frac=0.47,
                           fence_status=(0, 0, 0, 0), envelope_breaches=1),
    "negative": _snap(armed=True, mode=FlightMode.RTL, pos_w_m=(-812.25, -1033.5, -4.75),
                      vel_w_mps=(-3.5, -12.25, -1.5), euler_rad=(-0.6, -0.4, -3.1), omega_b_rps=(-2.0, -1.5, -0.7),
                      mission_t_s=-2.5, margin_frac=(-1.0, -3.0, -0.5), error_m=(-0.4, -0.2, -0.9),
                      home_w_m=(-10.0, -20.0, -1.0), throttle_frac=-0.3, fence_status=(1, 3, 3, 4_000_000),
                      failsafe_critical=True, battery_level=3,
                      battery=BatteryState(1, 14.8, -2.0, 1234.4, 56789.0, -0.1, True, True)),
    "extremes": _snap(time_us=2**40 + 123, pos_w_m=(9_000.0, -9_000.0, 5_000.0), vel_w_mps=(60.0, -60.0, 30.0),
                      euler_rad=(math.pi, -math.pi / 2, math.pi), omega_b_rps=(30.0, -30.0, 30.0),
                      events=(2**31 + 5, 0, 2**32 - 1), bus_tx=2**40, bus_rx=7, ticks=2**33 + 1,
                      violations=(2**31 - 1, 1, 0), envelope_breaches=65535, throttle_frac=1.7, link_ok=False,
                      fence_status=(1, 65535, 2, 2**32 - 1), battery_level=1,
                      battery=BatteryState(1, 99.0, 300.0, 2e6, 2e8, 1.5, False, False), mode=FlightMode.LAND,
                      armed=True),
    "raw_feed": _snap(on_ground=True, gps_fix=GpsFix(0, 320_000, 200_000, 473_977_421, 85_455_939, 488_003,
                                                     (1, -2, 0), 2, 4, 6, 16),
                      estimator=EstimatorStatus(0x33F, 0.1, 0.2, 0.3, 0.4, 0.012, 0.034, 0)),
    "raw_feed_flying": _snap(armed=True, mode=FlightMode.MISSION, flying_mission=True, vel_w_mps=(3.0, -4.0, 1.0),
                             gps_fix=GpsFix(0, 2**40, 2**40 - 120_000, -473_977_421, -85_455_939, -12_000,
                                            (-30_000, 40_000, -100), 65534, 65534, 3, 255),
                             estimator=EstimatorStatus(0xFFFFF, 2.5, 1e6, 0.0, 3.25, 7.5, 12.0, 0xFF),
                             battery=BatteryState(1, 22.2, 15.25, 3000.0, 1e5, 0.6, False, False)),
    "landing_battery": _snap(armed=True, mode=FlightMode.LAND, vel_w_mps=(0.0, 0.0, -0.8), battery_level=2,
                             battery=BatteryState(1, 22.2, 15.25, 3000.0, 1e5, 0.06, False, False)),
}
LINKS = [LinkFigures(), LinkFigures(dropped_frames=70000, signing_dropped=12, load_permille=1500, prearm_ok=True),
         LinkFigures(load_permille=12, prearm_ok=True, ground_contact=False)]
GPS = [GpsModel(), GpsModel(0.002, 0.02, True), GpsModel(0.3, 0.1, True), GpsModel(2.0, 0.5, True)]
STREAMED = sorted(set(DEFAULT_INTERVALS_S) - {M.MAVLINK_MSG_ID_MISSION_CURRENT})


def _same_fields(a, b) -> None:
    assert a.get_type() == b.get_type()
    for n in a.get_fieldnames():
        va, vb = getattr(a, n), getattr(b, n)
        if isinstance(va, float) and math.isnan(va):
            assert math.isnan(vb), n
        else:
            assert va == vb, n


def _cases():
    for name, s in [*SNAPSHOTS.items(), ("none", None)]:
        for li, link in enumerate(LINKS):
            for gi, gps in enumerate(GPS):
                yield pytest.param(s, link, gps, id=f"{name}-link{li}-gps{gi}")


@pytest.mark.parametrize("s,link,gps", list(_cases()))
def test_every_streamed_frame_is_pymavlinks(s, link, gps):
    for seq, sysid in ((0, 1), (17, 5), (255, 255)):
        tx = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
        tx.seq = seq
        for mid in STREAMED:
            msgs = messages(mid, s, ORIGIN, gps, link)
            args = fields(mid, s, ORIGIN, gps, link)
            assert len(args) == len(msgs)
            p = F.packer(mid)
            for a, m in zip(args, msgs):
                ours = F.frame(mid, p.payload(a), seq, sysid, 1)
                assert ours == m.pack(tx), m.get_type()
                assert F.frame(mid, F.payload_of(m), seq, sysid, 1) == ours
                rx = M.MAVLink(None)
                back = rx.parse_buffer(ours)
                assert back is not None and len(back) == 1
                assert (back[0].get_srcSystem(), back[0].get_srcComponent(), back[0].get_seq()) == (sysid, 1, seq)
                _same_fields(back[0], M.MAVLink(None).parse_buffer(m.pack(tx))[0])


def test_every_kind_is_exercised():
    """Each streamed kind yields at least one message from some snapshot (none is skipped)."""
    for mid in STREAMED:
        assert any(fields(mid, s, ORIGIN, GpsModel(), LinkFigures()) for s in SNAPSHOTS.values()), mid


@pytest.mark.parametrize("name", list(SNAPSHOTS))
def test_signed_frames_are_pymavlinks(name):
    s = SNAPSHOTS[name]
    for link_id in (0, 1):
        tx = M.MAVLink(None, srcSystem=3, srcComponent=1)
        sign_with(tx, KEY, link_id)
        clock = SigningClock()
        for mid in STREAMED:
            for a, m in zip(fields(mid, s, ORIGIN, GpsModel(), LinkFigures()),
                            messages(mid, s, ORIGIN, GpsModel(), LinkFigures())):
                theirs = pack_signed(m, tx, clock, 1.8e9)
                ours = F.signed_frame(mid, F.packer(mid).payload(a), tx.seq, 3, 1, KEY, link_id, clock.last_sent)
                assert ours == theirs, m.get_type()
                rx = M.MAVLink(None)
                rx.signing.secret_key = KEY
                back = rx.parse_buffer(ours)
                assert back is not None and len(back) == 1 and back[0].get_type() == m.get_type()


def test_object_packing_matches_for_the_links_other_messages():
    """MISSION_CURRENT (from the mission machine) and a STATUSTEXT, packed from the objects."""
    tx = M.MAVLink(None, srcSystem=2, srcComponent=1)
    for m in [MissionServer(2).mission_current(), M.MAVLink_statustext_message(4, b"signing: key rotated", 0, 0),
              M.MAVLink_mission_current_message(3, 7, 2, 0)]:
        assert F.frame(m.get_msgId(), F.payload_of(m), 0, 2, 1) == m.pack(tx), m.get_type()
