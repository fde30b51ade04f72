"""The ground link's telemetry on real UDP sockets (one GroundLink in this process): every
datagram is one frame, byte for byte what pymavlink packs from ``messages()`` for the snapshot
the link holds (unsigned), or a frame that verifies with the key with timestamps that only go
up (signed); the frames' sequence numbers count up by one, as one MAVLink channel's."""
from __future__ import annotations

import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "gcs"))
from gcs_harness import free_port  # noqa: E402

from autopilot.ground.link import GroundLink, GroundLinkConfig  # noqa: E402
from autopilot.ground.telemetry import Snapshot, messages  # noqa: E402
from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.modes import FlightMode  # noqa: E402
from contracts.ground.signing import SigningVerifier  # noqa: E402

SNAP = Snapshot(7_654_321, (1.5, -2.25, 3.0), (0.1, -0.2, 0.3), (0.01, -0.02, 0.5), (0.1, 0.2, -0.3), False, False,
                FlightMode.READY, 0.0, (1.0, 0.9, 0.8), (0.0, 0.01, -0.01), (1, 2, 3), 10, 20, 1000, (0, 0, 0), False)


def _link(key=None):
    tel = free_port()
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", tel))
    rx.settimeout(0.2)
    cfg = GroundLinkConfig(0, gcs_local_port=free_port(), gcs_remote_port=tel, api_local_port=free_port(),
                           api_remote_port=free_port(), signing_key=key)
    link = GroundLink(cfg, lambda: [], lambda n, v: None)
    link.snapshot = SNAP
    return link, rx


def _collect(rx, seconds: float) -> list[bytes]:
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            out.append(rx.recvfrom(65535)[0])
        except socket.timeout:
            pass
    return out


def test_unsigned_datagrams_are_pymavlinks_frames():
    link, rx = _link()
    link.start()
    try:
        got = _collect(rx, 2.3)
    finally:
        link.stop()
        rx.close()
    tx = M.MAVLink(None, srcSystem=1, srcComponent=1)
    expected = []
    for mid in link.ports[0].intervals:
        if mid == M.MAVLINK_MSG_ID_MISSION_CURRENT:
            expected.append(link.missions.mission_current())
            continue
        figs = [m for m in messages(mid, SNAP, link.origin, link.cfg.gps, link._figures(time.monotonic()))]
        expected += [m for m in figs if mid != M.MAVLINK_MSG_ID_SYS_STATUS]
    kinds = set()
    seqs = []
    for d in got:
        msgs = M.MAVLink(None).parse_buffer(d)
        assert msgs is not None and len(msgs) == 1
        kinds.add(msgs[0].get_type())
        seqs.append(d[4])
        if msgs[0].get_type() != "SYS_STATUS":   # its load figure moves
            tx.seq = d[4]   # pymavlink's frame of the same message with this frame's sequence number
            assert d in {m.pack(tx) for m in expected}, msgs[0].get_type()
    assert {"HEARTBEAT", "SYS_STATUS", "ATTITUDE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT", "NAMED_VALUE_INT",
            "MISSION_CURRENT", "HOME_POSITION", "GPS_RAW_INT", "ALTITUDE", "VFR_HUD"} <= kinds
    # one sequence counter per link: every frame the receiver saw is the one after the previous
    assert len(seqs) > 256 and all(b == (a + 1) % 256 for a, b in zip(seqs, seqs[1:]))


def test_signed_datagrams_verify_with_rising_timestamps():
    key = bytes(range(1, 33))
    link, rx = _link(key)
    link.start()
    try:
        got = _collect(rx, 1.2)
    finally:
        link.stop()
        rx.close()
    verifier = SigningVerifier(key)
    assert len(got) > 50
    for d in got:
        assert verifier.check(d, time.time()).passes   # also refuses a timestamp that does not go up
        assert d[-13] == 0   # link id 0 on the GCS link
    seqs = [d[4] for d in got]
    assert all(b == (a + 1) % 256 for a, b in zip(seqs, seqs[1:]))


def _next_heartbeat(rx, deadline_s: float, what: str):
    """(arrival [monotonic s], HEARTBEAT) of the next heartbeat on ``rx`` before ``deadline_s``."""
    while time.monotonic() < deadline_s:
        try:
            data = rx.recvfrom(65535)[0]
        except socket.timeout:
            continue
        for m in M.MAVLink(None).parse_buffer(data) or []:
            if m.get_type() == "HEARTBEAT":
                return time.monotonic(), m
    raise AssertionError(f"no HEARTBEAT {what}")


def test_a_heartbeat_goes_out_at_once_when_armed_or_the_mode_changes():
    """Arming, a mode change and disarming within one second are each announced by a HEARTBEAT
    at once, before the 1 Hz stream's next slot; the stream keeps its whole-second grid."""
    link, rx = _link()
    link.start()
    try:
        _next_heartbeat(rx, time.monotonic() + 3.0, "at start")
        t_stream, hb = _next_heartbeat(rx, time.monotonic() + 1.5, "from the 1 Hz stream")
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        seen = []
        for armed, mode in ((True, FlightMode.READY), (True, FlightMode.MISSION), (False, FlightMode.READY)):
            link.snapshot = SNAP._replace(armed=armed, mode=mode)
            t, hb = _next_heartbeat(rx, t_stream + 0.9, f"announcing armed={armed} {mode.name}")
            assert bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) is armed
            assert hb.custom_mode == (mode.value[0] << 16 | mode.value[1] << 24)   # PX4's layout
            seen.append(t)
        # the stream's next beat: one second after the last one, not one second after the changes
        t_next, _ = _next_heartbeat(rx, t_stream + 1.5, "from the stream after the changes")
        assert 0.8 < t_next - t_stream < 1.2, (t_stream, seen, t_next)
    finally:
        link.stop()
        rx.close()
