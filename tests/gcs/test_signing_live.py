"""MAVLink 2 signing against a real keyed vehicle (hexa-sim + hexa-autopilot --ground --signing-key),
with real clients: pymavlink without the key, with a wrong one and with the right one; a replayed
datagram; a ground station without the key reading telemetry; the SIG_DROP counter and the
autopilot log; key rotation by SETUP_SIGNING; MAVProxy's `signing key`; `hexa-gcs --signing-key`
for params and `log` (signatures kept in the .tlog, the key never in it). An unkeyed vehicle
answers SETUP_SIGNING with a STATUSTEXT and takes no key.

One keyed vehicle serves the module; tests run in file order and each leaves the vehicle as it
found it (parameter values restored, disarmed, the helix loaded, the key of the key file)."""
from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.signing import SigningClock, SigningVerifier, Verdict, pack_signed, sign_with  # noqa: E402
from gcs import cli  # noqa: E402
from gcs.link import GcsLink, Session, drive  # noqa: E402
from gcs.mission_client import MissionClient  # noqa: E402
from gcs.param_client import ParamClient  # noqa: E402
from gcs.plan_file import load_plan  # noqa: E402
from gcs.tlog import frame_length, read_records  # noqa: E402
from gcs_harness import PY, REPO, start_vehicle, stop_vehicle, wait_for  # noqa: E402
from mavproxy_driver import MavProxy as MavProxyDriver  # noqa: E402

PASS = "hexa-live-signing-passphrase"
KEY = hashlib.sha256(PASS.encode("ascii")).digest()          # MAVProxy's rule, by hand
WRONG = hashlib.sha256(b"hexa-wrong-passphrase").digest()
NEW_PASS = "hexa-rotated-passphrase"
NEW_KEY = hashlib.sha256(NEW_PASS.encode("ascii")).digest()
HELIX = REPO / "missions" / "plans" / "paper_helix.yaml"
PARAM = "POS_DIST_ACC"            # free in the paper scenario (no envelope check): any value in [0, 100]
SILENCE_S = 1.0                   # how long a dropped request waits for the answer that must not come
ARMED = M.MAV_MODE_FLAG_SAFETY_ARMED
HAVE_MAVPROXY = all(importlib.util.find_spec(m) is not None for m in ("MAVProxy", "future"))
MAVPROXY_MISSING = ("MAVProxy 1.8.70 (with 'future', which it imports without declaring it) is not installed: "
                    "pip install 'hexafleet[test]' future")


# ----------------------------------------------------------------------------- fixtures and helpers

class Monitor:
    """A keyed ground station in the background on its own component id (so its signed stream
    never races the tests' own): keeps every HEARTBEAT's armed flag and every SIG_DROP value."""

    def __init__(self, port: int) -> None:
        self.link = GcsLink([1], gcs_port_base=port, compid=180, signing_key=KEY)
        self.heartbeats: list[tuple[float, bool]] = []    # (monotonic time, armed)
        self.sig_drops: list[tuple[float, int]] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.link.heartbeat(time.monotonic())
            for m in self.link.recv(0.05):
                if (m.get_srcSystem(), m.get_srcComponent()) != (1, 1):
                    continue
                if m.get_type() == "HEARTBEAT":
                    self.heartbeats.append((time.monotonic(), bool(m.base_mode & ARMED)))
                elif m.get_type() == "NAMED_VALUE_INT" and m.name == "SIG_DROP":
                    self.sig_drops.append((time.monotonic(), m.value))

    def armed_after(self, t: float, timeout_s: float = 5.0) -> list[bool]:
        """The armed flags of the heartbeats since ``t``, once there is at least one."""
        wait_for(lambda: any(tt > t for tt, _ in self.heartbeats), timeout_s, "a HEARTBEAT at the keyed monitor")
        return [a for tt, a in self.heartbeats if tt > t]

    def sig_drop_after(self, t: float, timeout_s: float = 5.0) -> int:
        wait_for(lambda: any(tt > t for tt, _ in self.sig_drops), timeout_s, "SIG_DROP at the keyed monitor")
        return [v for tt, v in self.sig_drops if tt > t][-1]

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        self.link.close()


class Keyed:
    """The keyed vehicle, its background monitor and where it keeps its things."""

    def __init__(self, v, d: Path, key_file: Path) -> None:
        self.v, self.dir, self.key_file = v, d, key_file
        self.log = d / "autopilot.log"
        self.monitor: Monitor | None = None

    def armed(self) -> bool:
        """Armed in the vehicle's next HEARTBEAT."""
        return self.monitor.armed_after(time.monotonic())[-1]

    def alive(self) -> None:
        assert all(p.poll() is None for p in self.v.procs), "vehicle died:\n" + self.log.read_text()[-3000:]


@pytest.fixture(scope="module")
def keyed(tmp_path_factory):
    d = tmp_path_factory.mktemp("signed")
    key_file = d / "signing.key"
    key_file.write_text(PASS + "\n")
    v = start_vehicle(d, autopilot_args=("--signing-key", str(key_file)))
    k = Keyed(v, d, key_file)
    try:
        with GcsLink([1], gcs_port_base=v.gcs_port, signing_key=KEY) as link:
            heard = []

            def up() -> bool:
                k.alive()
                link.heartbeat(time.monotonic())
                heard.extend(m for m in link.recv(0.1) if m.get_type() == "NAMED_VALUE_FLOAT")
                return bool(heard)

            wait_for(up, 60, "the keyed vehicle's telemetry to a keyed ground station")
            c = MissionClient(1)
            items = load_plan(HELIX)
            r = drive(link, [Session(1, c, lambda now: c.start_upload(items, now))], 20).get(1)
            assert r is not None and r.ok, f"keyed helix upload failed: {r}"
        k.monitor = Monitor(v.gcs_port)
        yield k
    finally:
        if k.monitor is not None:
            k.monitor.close()
        stop_vehicle(v)


def _drive_one(v, client, start, key=KEY, limit_s=15.0):
    with GcsLink([1], gcs_port_base=v.gcs_port, signing_key=key) as link:
        return drive(link, [Session(1, client, start)], limit_s).get(1)


def param_value(k: Keyed, name: str = PARAM) -> float:
    """The vehicle's value of ``name``, read by a correctly keyed client."""
    c = ParamClient(1)
    r = _drive_one(k.v, c, lambda now: c.start_get(name, now))
    assert r is not None and r.ok, f"keyed read of {name} failed: {r}"
    return dict(r.values)[name]


def set_param(k: Keyed, value: float, name: str = PARAM) -> None:
    c = ParamClient(1)
    r = _drive_one(k.v, c, lambda now: c.start_set(name, value, now))
    assert r is not None and r.ok and dict(r.values)[name] == value, f"keyed set of {name} failed: {r}"


def mission_items(k: Keyed) -> int:
    c = MissionClient(1)
    r = _drive_one(k.v, c, lambda now: c.start_download(now))
    assert r is not None and r.ok, f"keyed mission download failed: {r}"
    return len(r.items)


def telemetry(k: Keyed, kind: str, timeout_s: float = 5.0, key: bytes = KEY, pred=lambda m: True):
    """The first ``kind`` from vehicle 1 at a keyed ground station (a peer once its heartbeat passes)."""
    with GcsLink([1], gcs_port_base=k.v.gcs_port, signing_key=key) as link:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            link.heartbeat(time.monotonic())
            for m in link.recv(0.05):
                if m.get_type() == kind and m.get_srcSystem() == 1 and m.get_srcComponent() == 1 and pred(m):
                    return m
    raise AssertionError(f"no {kind} from vehicle 1 within {timeout_s} s at a ground station keyed {key.hex()[:8]}")


class Raw:
    """A bare UDP endpoint: frames packed by a pymavlink encoder (signed with ``key`` if given,
    timestamps from a SigningClock), replies parsed without a key."""

    def __init__(self, port: int, key: bytes | None, compid: int, link_id: int = 0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.dest = ("127.0.0.1", port)
        self.tx = M.MAVLink(None, srcSystem=255, srcComponent=compid)
        sign_with(self.tx, key, link_id)
        self.clock = SigningClock()

    def pack(self, msg) -> bytes:
        return pack_signed(msg, self.tx, self.clock, time.time())

    def send(self, msg) -> bytes:
        data = self.pack(msg)
        self.sock.sendto(data, self.dest)
        return data

    def send_bytes(self, data: bytes) -> None:
        self.sock.sendto(data, self.dest)

    def collect(self, seconds: float, until=None) -> list:
        """Messages received within ``seconds`` (stops early once ``until(msg)`` is true)."""
        out, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, _ = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            rx = M.MAVLink(None)
            rx.robust_parsing = True
            for m in rx.parse_buffer(data) or []:
                out.append(m)
                if until is not None and until(m):
                    return out
        return out

    def close(self) -> None:
        self.sock.close()


def pymav(port: int, compid: int, key: bytes | None):
    """A pymavlink (mavutil) client on udpout, signing with ``key`` when given."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=compid,
                                      dialect="common")
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    return conn


def _param_set(value: float):
    return M.MAVLink_param_set_message(1, 1, PARAM.encode(), value, M.MAV_PARAM_TYPE_REAL32)


def _param_read():
    return M.MAVLink_param_request_read_message(1, 1, PARAM.encode(), -1)


def _is_param(m, value=None) -> bool:
    return m.get_type() == "PARAM_VALUE" and m.param_id == PARAM and (value is None or m.param_value == value)


def _last_chunk(m) -> bool:
    """A STATUSTEXT chunk that ends its text (shorter than 50 characters: common.xml)."""
    return m.get_type() == "STATUSTEXT" and len(m.text) < 50


def statustext_of(msgs) -> str:
    """The first whole STATUSTEXT in ``msgs``, its chunks joined by id and chunk_seq."""
    chunks: dict[int, dict[int, str]] = {}
    for m in msgs:
        if m.get_type() == "STATUSTEXT":
            chunks.setdefault(m.id, {})[m.chunk_seq] = m.text
            if len(m.text) < 50:
                parts = chunks.pop(m.id)
                return "".join(parts[k] for k in sorted(parts))
    raise AssertionError(f"no whole STATUSTEXT in {[m.get_type() for m in msgs]}")


def MavProxy(tmp: Path, port: int, passphrase: str | None) -> MavProxyDriver:
    """MAVProxy with the signing and param modules, keyed with `signing key PASSPHRASE` if given."""
    return MavProxyDriver(tmp, port, "signing,param", (f"signing key {passphrase}",) if passphrase else ())


# ----------------------------------------------------------------------------- an unkeyed vehicle

def test_an_unkeyed_vehicle_answers_setup_signing_with_a_statustext_and_takes_no_key(tmp_path):
    v = start_vehicle(tmp_path)
    g = Raw(v.gcs_port, None, 190)
    try:
        def heard() -> bool:
            assert all(p.poll() is None for p in v.procs), (tmp_path / "autopilot.log").read_text()
            g.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
            return any(m.get_type() == "HEARTBEAT" for m in g.collect(0.3))
        wait_for(heard, 60, "the unkeyed vehicle's first heartbeat")
        g.send(M.MAVLink_setup_signing_message(1, 1, list(KEY), 12345))
        text = statustext_of(g.collect(3.0, until=_last_chunk))
        assert text == "signing: this vehicle has no key and takes none from the network", text
        # still unsigned both ways: its frames carry no signature, an unsigned request is answered
        g.collect(0.2)
        g.send(_param_read())
        raw = []
        end = time.monotonic() + 3.0
        while time.monotonic() < end and not any(r[7] == M.MAVLINK_MSG_ID_PARAM_VALUE for r in raw):
            try:
                raw.append(g.sock.recvfrom(65535)[0])
            except socket.timeout:
                pass
        assert any(r[7] == M.MAVLINK_MSG_ID_PARAM_VALUE for r in raw), "no PARAM_VALUE after SETUP_SIGNING"
        assert raw and all(r[0] == 0xFD and not r[2] & 0x01 for r in raw), "the unkeyed vehicle started signing"
        # a keyed hexa-gcs refuses the unkeyed vehicle's unsigned answers and says why
        key_file = tmp_path / "key"
        key_file.write_text(PASS + "\n")
        r = subprocess.run([PY, "-m", "gcs.cli", "--gcs-port-base", str(v.gcs_port), "--signing-key", str(key_file),
                            "--timeout", "4", "params", "get", PARAM], cwd=REPO, capture_output=True, text=True,
                           timeout=30)
        assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
        assert "vehicle 1 sends unsigned frames" in r.stderr and "run without --signing-key" in r.stderr, r.stderr
    finally:
        g.close()
        stop_vehicle(v)
    log = (tmp_path / "autopilot.log").read_text()
    assert "SETUP_SIGNING from 127.0.0.1:" in log and "refused (no key set)" in log, log[-2000:]


def test_a_keyed_ground_station_believes_only_frames_signed_with_its_key():
    """GcsLink with a key: a forged PARAM_VALUE (unsigned, or signed with another key) from the
    vehicle's address is not taken as an answer; one signed with the key is."""
    link = GcsLink([1], gcs_port_base=0, signing_key=KEY)
    fake = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        fake.bind(("127.0.0.1", 0))
        dest = link.sock.getsockname()
        msg = M.MAVLink_param_value_message(PARAM.encode(), 9.0, M.MAV_PARAM_TYPE_REAL32, 1, 0)
        for key in (None, WRONG, KEY):
            tx = M.MAVLink(None, srcSystem=1, srcComponent=1)
            sign_with(tx, key, 0)
            fake.sendto(pack_signed(msg, tx, SigningClock(), time.time()), dest)
            got = link.recv(1.0)
            assert [m.get_type() for m in got] == ([] if key is not KEY else ["PARAM_VALUE"]), key
        assert link.refused[1] == 2 and link.unsigned_from[1] == 1
    finally:
        fake.close()
        link.close()


# ----------------------------------------------------------------------------- the keyed vehicle

def _pymavlink_requests(port: int, compid: int, key: bytes | None, value: float, seconds: float) -> list[str]:
    """PARAM_SET ``value``, arm and MISSION_COUNT from pymavlink signing with ``key`` (None: not
    signing), resent as a client retries; the types of everything that came back."""
    conn = pymav(port, compid, key)
    got: list[str] = []
    try:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
            conn.mav.param_set_send(1, 1, PARAM.encode(), value, M.MAV_PARAM_TYPE_REAL32)
            conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            conn.mav.mission_count_send(1, 1, 3, M.MAV_MISSION_TYPE_MISSION)
            t = time.monotonic() + 0.5
            while time.monotonic() < min(t, end):
                m = conn.recv_match(blocking=True, timeout=0.05)
                if m is not None:
                    got.append(m.get_type())
    finally:
        conn.close()
    return got


def test_clients_without_the_right_key_get_no_answer_and_change_nothing(keyed, tmp_path):
    """pymavlink without a key and with a wrong one (PARAM_SET, arm, MISSION_COUNT), MAVProxy without
    `signing key` (param set) and hexa-gcs without --signing-key (params set), all in one window."""
    before = param_value(keyed)
    t0 = time.monotonic()
    assert not any(keyed.monitor.armed_after(t0 - 2.0)), "armed before the test"
    n_items = mission_items(keyed)
    assert n_items == 16
    assert HAVE_MAVPROXY, MAVPROXY_MISSING
    mp = MavProxy(tmp_path, keyed.v.gcs_port, None)
    hexa = subprocess.Popen([PY, "-m", "gcs.cli", "--gcs-port-base", str(keyed.v.gcs_port), "params", "set", PARAM,
                             "2.5"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # without the key MAVProxy gets no parameter list: a file tells it the parameter, then its
        # PARAM_SET goes out unsigned three times, a second apart, and is never answered
        pfile = tmp_path / "one.parm"
        pfile.write_text(f"{PARAM} {before}\n")
        mp.send(f"param preload {pfile}", f"param set {PARAM} 1.25")
        results = {}
        threads = [threading.Thread(target=lambda who=who, key=key, c=c, val=val: results.__setitem__(
            who, _pymavlink_requests(keyed.v.gcs_port, c, key, val, 2 * SILENCE_S)))
            for who, key, c, val in (("pymavlink without the key", None, 191, before + 1.0),
                                     ("pymavlink with a wrong key", WRONG, 192, before + 2.0))]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30)
        for who, got in results.items():
            answers = [t for t in got if t in ("PARAM_VALUE", "COMMAND_ACK", "MISSION_REQUEST", "MISSION_REQUEST_INT")]
            assert not answers, f"{who}: the keyed vehicle answered {answers}"
            assert not got, f"{who}: the keyed vehicle sent {got} to a ground station whose frames it refuses"
        assert len(results) == 2
        _, err = hexa.communicate(timeout=30)
        assert hexa.returncode == 1 and "Traceback" not in err, err
        # the keyed vehicle sends an unkeyed station nothing at all: one line saying so, and why
        assert err.strip() == (f"hexa-gcs: no vehicle answered on udp:127.0.0.1:{keyed.v.gcs_port} within 1.5 s "
                               f"(is a fleet up? `.venv/bin/hexa-fleet up missions/scenarios/fleet_flight.yaml`; "
                               f"a signed fleet answers only with --signing-key FILE)"), err
        mp.expect(re.escape(f"timeout setting {PARAM} to 1.25"), 15)
    finally:
        if hexa.poll() is None:
            hexa.kill()
            hexa.communicate()
        mp.close()
    assert param_value(keyed) == before, "a PARAM_SET without the right key took effect"
    assert not any(keyed.monitor.armed_after(t0)), "the vehicle armed for a command without the right key"
    assert mission_items(keyed) == n_items, "the mission changed"


def test_pymavlink_with_the_right_key_sets_a_parameter_and_arms(keyed):
    before = param_value(keyed)
    new = before + 0.5
    conn = pymav(keyed.v.gcs_port, 193, KEY)
    try:
        conn.mav.param_set_send(1, 1, PARAM.encode(), new, M.MAV_PARAM_TYPE_REAL32)
        pv = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
        assert pv is not None, "no PARAM_VALUE within 5 s for a correctly signed PARAM_SET"
        assert pv.param_id == PARAM and pv.param_value == new
        assert conn.mav.signing.goodsig_count > 0 and conn.mav.signing.badsig_count == 0   # the vehicle signs
        assert param_value(keyed) == new
        conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None, "no COMMAND_ACK within 5 s for a correctly signed arm command"
        assert ack.command == M.MAV_CMD_COMPONENT_ARM_DISARM and ack.result == M.MAV_RESULT_ACCEPTED, ack
        assert keyed.armed(), "HEARTBEAT not armed after the accepted arm"
        conn.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
        cnt = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=5)
        assert cnt is not None and cnt.count == 16, f"MISSION_REQUEST_LIST: {cnt}"
    finally:
        conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        conn.close()
        set_param(keyed, before)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, f"disarm: {ack}"
    assert not keyed.armed(), "HEARTBEAT still armed after the accepted disarm"


def test_a_replayed_signed_datagram_is_dropped(keyed):
    before = param_value(keyed)
    a = before + 1.25
    g = Raw(keyed.v.gcs_port, KEY, 194)
    try:
        captured = g.pack(_param_set(a))
        g.send_bytes(captured)
        got = g.collect(5.0, until=lambda m: _is_param(m, a))
        assert any(_is_param(m, a) for m in got), "no PARAM_VALUE echo for the signed PARAM_SET"
        g.send(_param_set(before))                     # a fresh signed frame puts the value back
        got = g.collect(5.0, until=lambda m: _is_param(m, before))
        assert any(_is_param(m, before) for m in got), "no PARAM_VALUE echo for the fresh PARAM_SET"
        g.send_bytes(captured)                         # the same bytes again
        got = g.collect(SILENCE_S)                     # a peer now: telemetry flows, no PARAM_VALUE
        assert any(m.get_type() == "ATTITUDE" for m in got), "no telemetry at a keyed peer"
        assert not any(_is_param(m) for m in got), "the replayed PARAM_SET was answered"
    finally:
        g.close()
    assert param_value(keyed) == before, "the replayed PARAM_SET took effect"


def test_a_ground_station_without_the_key_reads_telemetry(keyed):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", keyed.v.telemetry_port))
    sock.settimeout(0.05)
    rx = M.MAVLink(None)                  # no key: signed frames parse as any other
    kinds: dict[str, int] = {}
    frames = []
    want = {"HEARTBEAT", "ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "SYS_STATUS"}
    try:
        end = time.monotonic() + 5.0
        while time.monotonic() < end and not want <= set(kinds):
            try:
                data, _ = sock.recvfrom(65535)
            except socket.timeout:
                continue
            for m in rx.parse_buffer(data) or []:
                kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
                frames.append(bytes(m.get_msgbuf()))
    finally:
        sock.close()
    assert want <= set(kinds), f"telemetry port heard only {kinds} in 5 s"
    assert "BAD_DATA" not in kinds
    # every frame is signed, with the vehicle's key and in order (link id 0: the GCS port)
    assert all(f[2] & 0x01 and f[-13] == 0 for f in frames)
    ver = SigningVerifier(KEY)
    assert {ver.check(f, time.time()) for f in frames} == {Verdict.ACCEPTED}
    assert {SigningVerifier(WRONG).check(f, time.time()) for f in frames} == {Verdict.BAD_SIGNATURE}


def test_sig_drop_counts_the_refused_frames_and_the_log_names_them(keyed):
    mon = keyed.monitor
    before = mon.sig_drop_after(time.monotonic())
    assert before > 0, "SIG_DROP is 0 after unsigned, wrong-key and replayed frames"
    g = Raw(keyed.v.gcs_port, None, 195)
    try:
        for _ in range(5):
            g.send(_param_read())
    finally:
        g.close()
    wait_for(lambda: mon.sig_drop_after(time.monotonic()) >= before + 5, 5,
             f"SIG_DROP to grow from {before} by the 5 unsigned frames")
    log = keyed.log.read_text()
    assert "ground link signed (MAVLink 2 signing, key from" in log
    for reason in ("unsigned", "bad signature", "timestamp not newer than its stream's"):
        assert f"({reason}); further drops are counted (NAMED_VALUE_INT SIG_DROP)" in log, (reason, log[-3000:])
    assert "signing: dropped PARAM_SET from system 255" in log or "signing: dropped HEARTBEAT from system 255" in log


def test_setup_signing_with_the_current_key_rotates_it_an_unsigned_one_is_dropped(keyed):
    old = Raw(keyed.v.gcs_port, KEY, 196)
    new = Raw(keyed.v.gcs_port, NEW_KEY, 197)
    bare = Raw(keyed.v.gcs_port, None, 198)
    try:
        old.send(M.MAVLink_setup_signing_message(1, 1, list(NEW_KEY), old.clock.next(time.time())))
        got = old.collect(5.0, until=lambda m: m.get_type() == "STATUSTEXT" and "rotated" in m.text)
        assert any(m.get_type() == "STATUSTEXT" and m.text == "signing: key rotated" for m in got), \
            [m.text for m in got if m.get_type() == "STATUSTEXT"]
        # the old key is refused now, the new one answered, and the vehicle signs with the new key
        old.collect(0.1)
        old.send(_param_read())
        assert not any(_is_param(m) for m in old.collect(SILENCE_S)), "the old key still works after rotation"
        new.send(_param_read())
        got = new.collect(5.0, until=_is_param)
        assert any(_is_param(m) for m in got), "the new key gets no answer after rotation"
        hb = telemetry(keyed, "ATTITUDE", key=NEW_KEY)
        assert SigningVerifier(NEW_KEY).check(bytes(hb.get_msgbuf()), time.time()) is Verdict.ACCEPTED
        assert SigningVerifier(KEY).check(bytes(hb.get_msgbuf()), time.time()) is Verdict.BAD_SIGNATURE
        # a zero key (MAVProxy's `signing remove`) is refused with a reason: the new key stays
        new.collect(0.05)
        new.send(M.MAVLink_setup_signing_message(1, 1, [0] * 32, 0))
        text = statustext_of(new.collect(5.0, until=_last_chunk))
        assert text == "signing: a zero key is refused; restart without a key to stop signing", text
        # an unsigned SETUP_SIGNING (back to the old key) is dropped: the new key stays
        bare.send(M.MAVLink_setup_signing_message(1, 1, list(KEY), 0))
        new.collect(0.05)
        new.send(_param_read())
        assert any(_is_param(m) for m in new.collect(5.0, until=_is_param)), "an unsigned SETUP_SIGNING took effect"
    finally:
        # back to the key of the key file, signed with the new one
        new.send(M.MAVLink_setup_signing_message(1, 1, list(KEY), new.clock.next(time.time())))
        for r in (old, new, bare):
            r.close()
    wait_for(lambda: _answers(keyed, KEY), 5, "the key file's key to work again after rotating back")
    assert "signing key rotated by system 255" in keyed.log.read_text()


def _answers(k: Keyed, key: bytes) -> bool:
    g = Raw(k.v.gcs_port, key, 199)
    try:
        g.send(_param_read())
        return any(_is_param(m) for m in g.collect(1.0, until=_is_param))
    finally:
        g.close()


# ----------------------------------------------------------------------------- MAVProxy

def test_mavproxy_with_the_passphrase_sets_a_parameter(keyed, tmp_path):
    """`signing key PASSPHRASE`: MAVProxy fetches the parameter list and sets one (without the
    passphrase it changes nothing: test_clients_without_the_right_key_get_no_answer_and_change_nothing)."""
    assert HAVE_MAVPROXY, MAVPROXY_MISSING   # the test extra installs it: missing is a failure, not a skip
    before = param_value(keyed)
    mp = MavProxy(tmp_path, keyed.v.gcs_port, PASS)
    try:
        mp.expect("Setup signing key", 15)
        mp.expect("parameters", 15)                  # "Received 117 parameters"
        mp.send(f"param set {PARAM} 1.5")
        wait_for(lambda: param_value(keyed) == 1.5, 10, f"MAVProxy's `param set {PARAM} 1.5` to take effect")
    finally:
        mp.close()
        set_param(keyed, before)


# ----------------------------------------------------------------------------- hexa-gcs

def _hexa_gcs(k: Keyed, *args: str, timeout: float = 30) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "gcs.cli", "--gcs-port-base", str(k.v.gcs_port), *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def test_hexa_gcs_params_set_with_the_key_file(keyed):
    """(without --signing-key it times out: test_clients_without_the_right_key_get_no_answer_and_change_nothing)"""
    before = param_value(keyed)
    try:
        r = _hexa_gcs(keyed, "--signing-key", str(keyed.key_file), "params", "set", PARAM, "2.5")
        assert r.returncode == 0, r.stderr
        assert r.stdout.split("\t")[1:] == [PARAM, "2.5\n"], r.stdout
        assert param_value(keyed) == 2.5
    finally:
        set_param(keyed, before)


def test_hexa_gcs_bad_key_files_are_one_line_user_errors(keyed, tmp_path, capsys):
    empty = tmp_path / "empty.key"
    empty.write_text("\n")
    for f, needle in ((tmp_path / "missing.key", "not found"), (empty, "empty")):
        code = cli.main(["--gcs-port-base", str(keyed.v.gcs_port), "--signing-key", str(f), "params", "get", PARAM])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and needle in err and str(f) in err, err


def test_hexa_gcs_log_keeps_signatures_and_never_the_key(keyed, tmp_path, capsys):
    out_dir = tmp_path / "logs"
    log = subprocess.Popen([PY, "-m", "gcs.cli", "--signing-key", str(keyed.key_file), "log", "--out", str(out_dir),
                            "--listen-port", str(keyed.v.telemetry_port)], cwd=REPO, stderr=subprocess.PIPE, text=True)
    tl = out_dir / "vehicle-1.tlog"
    try:
        def plan_logged() -> bool:
            assert log.poll() is None, log.stderr.read()
            if not tl.exists():
                return False
            ids = [f[7] | f[8] << 8 | f[9] << 16 for _, f in read_records(tl)]
            return (ids.count(M.MAVLINK_MSG_ID_MISSION_ITEM_INT) >= 16 and M.MAVLINK_MSG_ID_ATTITUDE in ids
                    and len(ids) > 50)
        # the logger downloads the plan with signed requests: its items in the log show it is heard
        wait_for(plan_logged, 20, "the keyed logger's tlog to hold the plan's 16 MISSION_ITEM_INT")
    finally:
        log.send_signal(signal.SIGTERM)
        _, stderr = log.communicate(timeout=10)
    assert log.returncode == 0, stderr
    recs = read_records(tl)
    assert len(recs) > 50
    for _, f in recs:              # every frame as it came: signed, its 13-byte signature block kept
        assert f[0] == 0xFD and f[2] & 0x01 and len(f) == 10 + f[1] + 2 + 13 == frame_length(f), f.hex()
    ver = SigningVerifier(KEY)
    assert {ver.check(f, time.time()) for _, f in recs} == {Verdict.ACCEPTED}
    for p in (tl, out_dir / "vehicle-1.tlog.wall"):
        blob = p.read_bytes()
        for secret in (PASS.encode(), KEY, KEY.hex().encode(), KEY.hex().upper().encode()):
            assert secret not in blob, f"{p.name} holds the key or passphrase"
    conn = mavutil.mavlink_connection(str(tl), dialect="common")
    n = 0
    while conn.recv_match() is not None:
        n += 1
    assert n == len(recs)
    code = cli.main(["report", str(tl)])
    out, err = capsys.readouterr()
    assert code == 0, err
    row = out.strip().splitlines()[2].split()                   # under the two header lines
    assert row[0] == "1" and int(row[1]) == len(recs), out



def test_a_keyed_logger_logs_everything_but_acts_only_on_verified_frames(tmp_path):
    """hexa-gcs log --signing-key: an unsigned HEARTBEAT is logged as it came but starts no plan
    download (a forged vehicle cannot feed it a plan); a signed one does."""
    from gcs.logger import FleetLogger
    from gcs_harness import free_port
    port = free_port()
    logger = FleetLogger(tmp_path / "logs", "127.0.0.1", port, signing_key=KEY)
    fake = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        fake.bind(("127.0.0.1", 0))
        hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_HEXAROTOR, M.MAV_AUTOPILOT_GENERIC, 0, 0, M.MAV_STATE_STANDBY, 3)
        for key in (None, KEY):
            tx = M.MAVLink(None, srcSystem=9, srcComponent=1)
            sign_with(tx, key, 0)
            fake.sendto(pack_signed(hb, tx, SigningClock(), time.time()), ("127.0.0.1", port))
            logger.step(0.5)
            assert logger.vehicles[9].downloads == (0 if key is None else 1), key
        assert logger.vehicles[9].writer.records == 2           # both logged as they came
    finally:
        fake.close()
        logger.close()
