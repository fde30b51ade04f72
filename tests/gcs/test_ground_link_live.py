"""The vehicle's ground link under abuse, over real UDP against a real autopilot process
(GROUND_LINK.md "Robustness"): garbage, bad CRCs, unknown message ids and a flood are dropped
and counted while the heartbeat keeps its 1 Hz; the link answers while the simulation is
paused (it runs on wall time); SET_MESSAGE_INTERVAL changes a stream's rate."""
from __future__ import annotations

import os
import signal
import socket
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gcs_harness import start_vehicle, stop_vehicle, wait_for  # noqa: E402

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as M  # noqa: E402


class Gcs:
    """A bare MAVLink 2 endpoint talking to the vehicle's GCS-link socket."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.dest = ("127.0.0.1", port)
        self.tx = M.MAVLink(None, srcSystem=255, srcComponent=190)

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.tx), self.dest)

    def raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.dest)

    def collect(self, seconds: float) -> list[tuple[float, object]]:
        out, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, _ = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            rx = M.MAVLink(None)
            rx.robust_parsing = True
            for m in rx.parse_buffer(data) or []:
                out.append((time.monotonic(), m))
        return out


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    v = start_vehicle(tmp_path_factory.mktemp("live"))
    g = Gcs(v.gcs_port)
    try:
        def heard() -> bool:
            g.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
            return any(m.get_type() == "HEARTBEAT" for _, m in g.collect(0.3))
        wait_for(heard, 60, "the vehicle's first heartbeat")
        yield v, g
    finally:
        stop_vehicle(v)


def _of(msgs, kind):
    return [(t, m) for t, m in msgs if m.get_type() == kind and m.get_srcSystem() == 1]


def test_garbage_bad_crc_unknown_ids_and_flood_are_dropped_and_counted(vehicle):
    v, g = vehicle
    seen = []
    wait_for(lambda: seen.extend(_of(g.collect(0.3), "SYS_STATUS")) or seen, 10, "a SYS_STATUS (1 Hz)")
    before = seen[-1][1].errors_comm
    good = M.MAVLink_param_request_read_message(1, 1, b"ATT_C1_R", -1).pack(g.tx)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0x5A
    unknown = bytes([0xFD, 4, 0, 0, 7, 255, 190, 0x39, 0x30, 0x00]) + b"\x01\x02\x03\x04" + b"\x00\x00"  # id 12345
    t_end = time.monotonic() + 2.5
    sent = 0
    while time.monotonic() < t_end:  # a flood: ~20k datagrams/s for 2.5 s, far beyond the 2000/s budget
        for d in (b"garbage" * 8, bytes(bad_crc), unknown):
            g.raw(d)
            sent += 1
    msgs = g.collect(3.5)
    beats = [t for t, _ in _of(msgs, "HEARTBEAT")]
    assert len(beats) >= 3, "the heartbeat stopped under the flood"
    assert max(b - a for a, b in zip(beats, beats[1:])) < 1.6
    after = _of(msgs, "SYS_STATUS")[-1][1].errors_comm
    assert after - before > 100, (before, after, sent)   # counted, not parsed
    # and it still answers a well-formed request afterwards
    g.raw(good)
    vals = []
    wait_for(lambda: vals.extend(_of(g.collect(0.2), "PARAM_VALUE")) or vals, 5, "the PARAM_VALUE answer")
    assert vals[0][1].param_id.rstrip("\x00") == "ATT_C1_R"


def test_link_answers_while_the_simulation_is_paused(vehicle):
    v, g = vehicle
    sim = v.procs[1]
    os.kill(sim.pid, signal.SIGSTOP)
    try:
        g.collect(0.5)
        g.send(M.MAVLink_param_request_read_message(1, 1, b"POS_C1_X", -1))
        msgs = g.collect(2.5)
        assert _of(msgs, "PARAM_VALUE"), "no answer while the simulator is paused"
        assert len(_of(msgs, "HEARTBEAT")) >= 2
        times = {m.time_boot_ms for _, m in _of(msgs, "ATTITUDE")}
        assert len(times) <= 2, "sim time advanced while the simulator was stopped"
    finally:
        os.kill(sim.pid, signal.SIGCONT)


def test_set_message_interval_changes_the_rate(vehicle):
    v, g = vehicle
    g.send(M.MAVLink_command_long_message(1, 1, 511, 0, M.MAVLINK_MSG_ID_ATTITUDE, 500000, 0, 0, 0, 0, 0))
    acks = [m for _, m in _of(g.collect(0.5), "COMMAND_ACK") if m.command == 511]
    assert acks and acks[0].result == M.MAV_RESULT_ACCEPTED
    n = len(_of(g.collect(3.0), "ATTITUDE"))
    assert 4 <= n <= 8, n          # 2 Hz for 3 s
    g.send(M.MAVLink_command_long_message(1, 1, 511, 1, M.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0))
    g.collect(0.3)
    n = len(_of(g.collect(2.0), "ATTITUDE"))
    assert n >= 30, n              # back to the default 20 Hz


def test_message_intervals_are_per_link(vehicle):
    """PX4 scopes SET_MESSAGE_INTERVAL to the link it came on: turning ATTITUDE off on the GCS
    link leaves the API link's stream (a MAVSDK there) untouched."""
    v, g = vehicle
    api = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    api.bind(("127.0.0.1", v.api_remote_port))
    api.settimeout(0.05)

    def attitudes(sock_collect) -> int:
        return len(_of(sock_collect, "ATTITUDE"))

    def api_collect(seconds: float):
        out, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, _ = api.recvfrom(65535)
            except socket.timeout:
                continue
            rx = M.MAVLink(None)
            rx.robust_parsing = True
            out += [(time.monotonic(), m) for m in rx.parse_buffer(data) or []]
        return out
    try:
        g.send(M.MAVLink_command_long_message(1, 1, 511, 0, M.MAVLINK_MSG_ID_ATTITUDE, -1, 0, 0, 0, 0, 0))
        g.collect(0.3)
        api_collect(0.1)
        assert attitudes(g.collect(1.5)) == 0                 # off on the GCS link
        assert attitudes(api_collect(1.5)) >= 15              # still 20 Hz on the API link
    finally:
        g.send(M.MAVLink_command_long_message(1, 1, 511, 0, M.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0))
        api.close()
