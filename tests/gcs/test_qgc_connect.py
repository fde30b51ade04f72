"""QGroundControl's connect sequence against a real vehicle (hexa-sim + hexa-autopilot --ground,
rigid plant resting on its ground), by a pymavlink client with QGC's identity (255/190) on the
vehicle's GCS port, through a seeded lossy proxy that drops 20 % of the PARAM_VALUE datagrams and
5 % of everything else both ways (plus duplicates and reordering), so that parameters really go
missing and are re-requested as QGC does.

The steps follow QGC's InitialConnectStateMachine, in file order (one vehicle and one client
serve the module): wait for HEARTBEAT; REQUEST_MESSAGE(AUTOPILOT_VERSION); REQUEST_PROTOCOL_VERSION
and component metadata (QGC needs an answer, whatever it is, to move on); PARAM_REQUEST_LIST, then
the missing indices one by one with PARAM_REQUEST_READ(param_index) in batches; the MISSION, FENCE
and RALLY plans downloaded; HOME_POSITION requested; message intervals set; MAVLink FTP tried
(parameter cache) and given up on its NAK. The plans (mission, a fence, two rally points) are
uploaded first over a clean link with hexa-gcs's own clients, and the parameters are read there
once too (the clean read the lossy one must equal).
"""
from __future__ import annotations

import os
import time

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from gcs.link import GcsLink, Session, drive  # noqa: E402
from gcs.mission_client import MissionClient  # noqa: E402
from gcs.param_client import ParamClient  # noqa: E402
from gcs_harness import LossyProxy, start_vehicle, stop_vehicle, wait_for  # noqa: E402

QGC_ID = (255, 190)
VEHICLE = (1, 1)
UID = 0x4845584100000000 + 1                 # "HEXA" + sysid (GROUND_LINK.md)
LAT0, LON0 = 47.397742, 8.545594             # the vehicle's home (GROUND_LINK.md default)
RETRY_S = 0.3                                # client re-send period on the lossy link
PARAM_BATCH = 10                             # QGC re-requests missing parameters in batches
#: reads per missing parameter: QGC makes 5; doubled so that the link's loss (a read or its answer
#: lost: 1 - 0.8 * 0.95 = 24 %) cannot fail a run by chance (0.24 ** 10 per parameter)
PARAM_TRIES = 10
SEED = 20261212


def _e7(deg: float) -> int:
    return int(round(deg * 1e7))


def _item(seq, frame, cmd, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0, mission_type=0, current=0):
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, current, 1, p1, p2, p3, p4, x, y, z,
                                              mission_type)


REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
MISSION_ITEMS = [
    _item(0, REL, M.MAV_CMD_NAV_TAKEOFF, x=_e7(LAT0), y=_e7(LON0), z=3.0, current=1),
    _item(1, REL, M.MAV_CMD_NAV_WAYPOINT, p2=1.0, x=_e7(LAT0 + 0.00002), y=_e7(LON0 + 0.00002), z=3.0),
    _item(2, REL, M.MAV_CMD_NAV_LAND, x=_e7(LAT0 + 0.00002), y=_e7(LON0 + 0.00002), z=0.0),
]
_D = 0.0003                                   # ~33 m
FENCE_ITEMS = [_item(k, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, p1=4.0,
                     x=_e7(LAT0 + a * _D), y=_e7(LON0 + b * _D), mission_type=1)
               for k, (a, b) in enumerate([(1, 1), (1, -1), (-1, -1), (-1, 1)])]
FENCE_ITEMS.append(_item(4, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, p1=3.0,
                         x=_e7(LAT0 + 0.0002), y=_e7(LON0), mission_type=1))
RALLY_ITEMS = [   # QGC sends rally points in GLOBAL_RELATIVE_ALT (3) inside MISSION_ITEM_INT
    _item(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT, x=_e7(LAT0 + 0.0001),
          y=_e7(LON0 - 0.0001), z=10.0, mission_type=2),
    _item(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT, x=_e7(LAT0 - 0.00015),
          y=_e7(LON0 + 0.00005), z=12.5, mission_type=2),
]
PLANS = {0: MISSION_ITEMS, 1: FENCE_ITEMS, 2: RALLY_ITEMS}
ITEM_FIELDS = ("seq", "frame", "command", "autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z",
               "mission_type")


def _fields(it) -> tuple:
    return tuple(float(np.float32(getattr(it, f))) if isinstance(getattr(it, f), float) else getattr(it, f)
                 for f in ITEM_FIELDS)


# ----------------------------------------------------------------------------- the lossy link

def _msgid(data: bytes) -> int:
    if len(data) >= 10 and data[0] == 0xFD:
        return data[7] | data[8] << 8 | data[9] << 16
    if len(data) >= 6 and data[0] == 0xFE:
        return data[5]
    return -1


class ParamLossProxy(LossyProxy):
    """LossyProxy (seeded) dropping ``p_param`` of the PARAM_VALUE datagrams down to the client and
    ``p_drop`` of every other datagram both ways (the vehicle sends one frame per datagram)."""

    def __init__(self, vehicle_port: int, rng, p_param: float, p_drop: float, p_dup: float, p_hold: float):
        self.p_param, self.p_other, self.param_dropped = p_param, p_drop, 0
        super().__init__(vehicle_port, rng, p_drop, p_dup, p_hold)

    def _out(self, way: str, data: bytes) -> None:
        param = way == "down" and _msgid(data) == M.MAVLINK_MSG_ID_PARAM_VALUE
        self.p_drop = self.p_param if param else self.p_other
        before = self.stats["dropped"]
        super()._out(way, data)
        if param and self.stats["dropped"] > before:
            self.param_dropped += 1


class Qgc:
    """The ground station: pymavlink on one UDP socket, QGC's ids, a 1 Hz GCS heartbeat; every
    message from the vehicle is kept with its arrival time (monotonic)."""

    def __init__(self, port: int) -> None:
        self.m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=QGC_ID[0],
                                            source_component=QGC_ID[1])
        assert mavutil.mavlink20(), "pymavlink must speak MAVLink 2 (MAVLINK20=1 before the import)"
        self.log: list[tuple[float, object]] = []
        self._beat = 0.0
        self.confirmation = 0

    def pump(self, seconds: float, until=None):
        """Receive for ``seconds`` or until ``until(msg)`` holds for a message (returned)."""
        end = time.monotonic() + seconds
        while True:
            now = time.monotonic()
            if now >= self._beat:
                self._beat = now + 1.0
                self.m.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
            if now >= end:
                return None
            msg = self.m.recv_match(blocking=True, timeout=min(0.02, end - now))
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if (msg.get_srcSystem(), msg.get_srcComponent()) != VEHICLE:
                continue
            self.log.append((time.monotonic(), msg))
            if until is not None and until(msg):
                return msg

    def messages(self, kind: str, t0: float = 0.0, t1: float = float("inf")) -> list:
        return [m for t, m in self.log if t0 <= t < t1 and m.get_type() == kind]

    def command(self, cmd: int, *params: float, want=None, tries: int = 8):
        """COMMAND_LONG with QGC's retries (confirmation counting up); returns (ack, wanted message
        or None). ``want(msg)``: a message the command must also bring (REQUEST_MESSAGE)."""
        p = list(params) + [0.0] * (7 - len(params))
        ack, got = None, None
        for k in range(tries):
            self.m.mav.command_long_send(*VEHICLE, cmd, k, *p)
            end = time.monotonic() + RETRY_S * 2
            while time.monotonic() < end and (ack is None or (want is not None and got is None)):
                msg = self.pump(end - time.monotonic(),
                                until=lambda m: (m.get_type() == "COMMAND_ACK" and m.command == cmd)
                                or (want is not None and want(m)))
                if msg is None:
                    break
                if msg.get_type() == "COMMAND_ACK" and msg.command == cmd:
                    ack = msg
                elif want is not None and want(msg):
                    got = msg
            if ack is not None and (want is None or got is not None or ack.result != M.MAV_RESULT_ACCEPTED):
                return ack, got
        return ack, got

    def close(self) -> None:
        self.m.close()


# ----------------------------------------------------------------------------- fixtures

def _transfer(v, client, start, limit_s=15.0):
    with GcsLink([1], gcs_port_base=v.gcs_port) as link:
        return drive(link, [Session(1, client, start)], limit_s).get(1)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """The vehicle with its three plans uploaded and its parameters read over a clean link."""
    d = tmp_path_factory.mktemp("qgc")
    # on the state feed: the checks at rest hold positions to the millimetre (the flight noise's 2 mm;
    # on the raw feed the resting estimate wanders by centimetres, the barometer's height noise)
    v = start_vehicle(d, "fleet_flight.yaml", "paper_helix_fleet.yaml", state_feed=True)
    proxy = None
    try:
        with GcsLink([1], gcs_port_base=v.gcs_port) as link:
            seen = set()

            def up() -> bool:
                assert all(p.poll() is None for p in v.procs), (d / "autopilot.log").read_text()[-3000:]
                link.heartbeat(time.monotonic())
                seen.update(m.get_type() for m in link.recv(0.1))
                return {"HOME_POSITION", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"} <= seen
            wait_for(up, 60, "the vehicle's position telemetry")
        for mtype, items in PLANS.items():
            c = MissionClient(1)
            r = _transfer(v, c, lambda now, c=c, items=items, mtype=mtype: c.start_upload(items, now, mtype))
            assert r is not None and r.ok, f"clean upload of plan type {mtype} failed: {r}"
        c = ParamClient(1)
        r = _transfer(v, c, lambda now: c.start_list(now))
        assert r is not None and r.ok, f"clean parameter list failed: {r}"
        clean = dict(r.values)
        proxy = ParamLossProxy(v.gcs_port, np.random.default_rng(SEED), p_param=0.2, p_drop=0.05, p_dup=0.02,
                               p_hold=0.02)
        q = Qgc(proxy.port)
        yield {"vehicle": v, "clean_params": clean, "proxy": proxy, "qgc": q, "dir": d}
        q.close()
    finally:
        if proxy is not None:
            proxy.close()
        stop_vehicle(v)


@pytest.fixture(scope="module")
def qgc(setup) -> Qgc:
    return setup["qgc"]


# ----------------------------------------------------------------------------- QGC's steps, in order

def test_1_heartbeat_identifies_a_mavlink2_hexarotor(qgc):
    hb = qgc.pump(10, until=lambda m: m.get_type() == "HEARTBEAT")
    assert hb is not None, "no HEARTBEAT through the proxy within 10 s"
    assert hb.get_msgbuf()[0] == 0xFD, "HEARTBEAT not in a MAVLink 2 frame"
    assert (hb.type, hb.autopilot, hb.mavlink_version) == (M.MAV_TYPE_HEXAROTOR, M.MAV_AUTOPILOT_GENERIC, 3)
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == M.MAV_STATE_STANDBY


def test_2_autopilot_version_by_request_message(qgc):
    ack, av = qgc.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                          want=lambda m: m.get_type() == "AUTOPILOT_VERSION")
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
    assert (ack.target_system, ack.target_component) == QGC_ID
    assert av is not None, "REQUEST_MESSAGE(148) accepted but no AUTOPILOT_VERSION"
    need = M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av.capabilities & need == need, hex(av.capabilities)
    # QGC's GeoFenceManager / RallyPointManager::supported() test these bits: without them it
    # neither downloads nor uploads fence and rally plans (and greys them out in its Plan view)
    fence_rally = M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    assert av.capabilities & fence_rally == fence_rally, f"capabilities {av.capabilities:#x} lack FENCE/RALLY"
    assert not av.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP      # FTP is answered with NAK only
    assert av.uid == UID


def test_3_protocol_version_and_component_metadata_are_answered(qgc):
    """QGC waits for an ACK (any result) before it moves on; silence costs it its retries."""
    ack, _ = qgc.command(M.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1.0)
    assert ack is not None, "MAV_CMD_REQUEST_PROTOCOL_VERSION got no COMMAND_ACK"
    for mid in (397, 395):             # COMPONENT_METADATA, COMPONENT_INFORMATION (QGC metadata)
        ack, _ = qgc.command(M.MAV_CMD_REQUEST_MESSAGE, mid)
        assert ack is not None and ack.result != M.MAV_RESULT_ACCEPTED, (mid, ack)


def test_4_parameters_under_loss_with_missing_indices_re_requested(setup, qgc):
    proxy, clean = setup["proxy"], setup["clean_params"]
    got: dict[int, object] = {}
    counts: set[int] = set()

    def take(m) -> bool:
        """Keep a PARAM_VALUE (a duplicate must equal the first copy); True for PARAM_VALUE."""
        if m.get_type() != "PARAM_VALUE":
            return False
        counts.add(m.param_count)
        prev = got.setdefault(m.param_index, m)
        assert (prev.param_id, prev.param_value) == (m.param_id, m.param_value), (prev, m)
        return True

    def collect(idle_s: float) -> None:
        """Until no PARAM_VALUE for ``idle_s``."""
        while qgc.pump(idle_s, until=take) is not None:
            pass

    for _ in range(PARAM_TRIES):      # QGC re-sends the list request when nothing at all came
        qgc.m.mav.param_request_list_send(*VEHICLE)
        collect(0.5)
        if got:
            break
    assert got, "no PARAM_VALUE after PARAM_REQUEST_LIST"
    total = next(iter(got.values())).param_count
    re_requested: dict[int, int] = {}
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline:
        missing = [k for k in range(total) if k not in got]
        if not missing:
            break
        batch = [k for k in missing if re_requested.get(k, 0) < PARAM_TRIES][:PARAM_BATCH]
        assert batch, f"parameters {missing} still missing after {PARAM_TRIES} reads each"
        for k in batch:
            re_requested[k] = re_requested.get(k, 0) + 1
            qgc.m.mav.param_request_read_send(*VEHICLE, b"", k)
        collect(RETRY_S + 0.1)
    assert proxy.param_dropped > 0 and re_requested, "the proxy dropped no PARAM_VALUE: nothing was re-requested"
    assert counts == {total}, f"param_count not consistent: {sorted(counts)}"
    assert sorted(got) == list(range(total)), "indices are not 0..param_count-1"
    names = [got[k].param_id for k in range(total)]
    assert len(set(names)) == total, "duplicate parameter names"
    assert all(got[k].param_type == M.MAV_PARAM_TYPE_REAL32 for k in range(total))
    assert {got[k].param_id: float(np.float32(got[k].param_value)) for k in range(total)} == \
        {n: float(np.float32(v)) for n, v in clean.items()}
    # a single read by name (QGC's refresh of one parameter) answers the same index and value
    name = names[total // 2]
    for _ in range(PARAM_TRIES):
        qgc.m.mav.param_request_read_send(*VEHICLE, name.encode("ascii"), -1)
        m = qgc.pump(RETRY_S * 2, until=lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name)
        if m is not None:
            break
    assert m is not None and m.param_index == total // 2 and m.param_count == total
    assert float(np.float32(m.param_value)) == float(np.float32(clean[name]))


@pytest.mark.parametrize("mtype", [0, 1, 2], ids=["mission", "fence", "rally"])
def test_5_plans_download_as_uploaded(qgc, mtype):
    """QGC's PlanManager: REQUEST_LIST, REQUEST_INT per item with retries, final ACK."""
    count = None
    for _ in range(8):
        qgc.m.mav.mission_request_list_send(*VEHICLE, mtype)
        c = qgc.pump(RETRY_S * 2, until=lambda m: m.get_type() == "MISSION_COUNT" and m.mission_type == mtype)
        if c is not None:
            assert (c.target_system, c.target_component) == QGC_ID
            count = c.count
            break
    assert count == len(PLANS[mtype]), count
    items = []
    for k in range(count):
        it = None
        for _ in range(8):
            qgc.m.mav.mission_request_int_send(*VEHICLE, k, mtype)
            it = qgc.pump(RETRY_S * 2, until=lambda m: m.get_type() == "MISSION_ITEM_INT" and m.seq == k
                          and m.mission_type == mtype)
            if it is not None:
                break
        assert it is not None, f"item {k} of plan type {mtype} never came"
        assert (it.target_system, it.target_component) == QGC_ID
        items.append(it)
    qgc.m.mav.mission_ack_send(*VEHICLE, M.MAV_MISSION_ACCEPTED, mtype)
    assert [_fields(i) for i in items] == [_fields(i) for i in PLANS[mtype]]


def test_6_home_position_agrees_with_the_position_at_rest(qgc):
    t0 = time.monotonic()
    ack, home = qgc.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION,
                            want=lambda m: m.get_type() == "HOME_POSITION")
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED and home is not None, ack
    qgc.pump(1.2)
    gpi = qgc.messages("GLOBAL_POSITION_INT", t0 - 1.5)
    lpn = qgc.messages("LOCAL_POSITION_NED", t0 - 1.5)
    homes = qgc.messages("HOME_POSITION", t0 - 1.5)
    assert len(gpi) >= 3 and len(lpn) >= 10, (len(gpi), len(lpn))
    # at rest and before any arming home is where the vehicle rests: the same point in every frame
    assert {(h.latitude, h.longitude, h.altitude) for h in homes} == {(home.latitude, home.longitude, home.altitude)}
    lat = np.mean([m.lat for m in gpi])
    lon = np.mean([m.lon for m in gpi])
    alt = np.mean([m.alt for m in gpi])
    assert abs(home.latitude - lat) <= 3 and abs(home.longitude - lon) <= 3, (home, lat, lon)   # 1e-7 deg
    assert abs(home.altitude - alt) <= 12, (home.altitude, alt)                                 # mm
    assert max(abs(m.relative_alt) for m in gpi) <= 15
    for axis, h in zip("xyz", (home.x, home.y, home.z)):
        assert abs(h - np.mean([getattr(m, axis) for m in lpn])) <= 0.012, (axis, h)
    # and home is near the scenario's resting point (0, 0.5, 0) W = (0, -0.5, 0) NED
    assert abs(home.x) < 0.05 and abs(home.y + 0.5) < 0.05 and abs(home.z) < 0.05
    # a fence is loaded: FENCE_STATUS streams, not breached
    fs = qgc.messages("FENCE_STATUS")
    assert fs and fs[-1].breach_status == 0


def _rate(qgc: Qgc, seconds: float, kind: str = "GLOBAL_POSITION_INT") -> float:
    t0 = time.monotonic()
    qgc.pump(seconds)
    return len(qgc.messages(kind, t0)) / (time.monotonic() - t0)


def test_7_set_message_interval_up_off_and_back_to_default(qgc):
    gpi = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT

    def interval(us: float) -> None:
        ack, _ = qgc.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, us)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, (us, ack)
        qgc.pump(0.3)

    try:
        default = _rate(qgc, 1.6)
        interval(50_000)                      # 20 Hz
        fast = _rate(qgc, 1.2)
        interval(-1)                          # off
        t0 = time.monotonic()
        qgc.pump(1.2)
        off = len(qgc.messages("GLOBAL_POSITION_INT", t0))
        interval(0)                           # the default again
        back = _rate(qgc, 1.6)
    finally:
        qgc.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 0)
    # default 5 Hz (GROUND_LINK.md); 5 % loss on the proxy and a loaded 2-core machine (the rate
    # measured there has been seen at half the nominal): generous bounds, the ratios matter
    assert 1.5 <= default <= 7.5, default
    assert fast / default >= 2.0, (fast, default)
    assert off <= 1, off
    assert 0.5 <= back / default <= 2.0, (back, default)


def test_8_ftp_is_answered_with_a_nak_so_the_client_falls_back(qgc):
    """QGC / MAVProxy try MAVLink FTP for the parameter cache; a NAK (opcode 129) answering the
    request's seq + 1 with the request's opcode makes them fall back at once."""
    for seq, opcode, path in ((41, 4, b"@PARAM/param.pck?withdefaults=1"),    # OpenFileRO
                              (900, 3, b"/")):                                # ListDirectory
        payload = bytearray(251)
        payload[0:2] = seq.to_bytes(2, "little")
        payload[3], payload[4] = opcode, len(path)
        payload[12:12 + len(path)] = path
        nak = None
        for _ in range(8):
            qgc.m.mav.file_transfer_protocol_send(0, *VEHICLE, list(payload))
            # as QGC's FTPManager: an answer is the one whose seq follows the request's (a late
            # answer to an earlier re-sent request is not it)
            nak = qgc.pump(RETRY_S * 2, until=lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL"
                           and int.from_bytes(bytes(m.payload[0:2]), "little") == (seq + 1) & 0xFFFF)
            if nak is not None:
                break
        assert nak is not None, f"no FTP answer with seq {seq + 1} to opcode {opcode}"
        assert (nak.target_network, nak.target_system, nak.target_component) == (0, *QGC_ID)
        p = bytes(nak.payload)
        assert int.from_bytes(p[0:2], "little") == seq + 1
        assert p[3] == 129, f"opcode {p[3]}, not NAK"
        assert p[5] == opcode, f"req_opcode {p[5]}, not the request's {opcode}"
        assert p[4] == 1, "a NAK carries its error code as 1 data byte"
        # MAV_FTP_ERR_UNKNOWNCOMMAND (7): the server offers no FTP (8 would be FileExists)
        assert p[12] == 7, f"NAK error code {p[12]}"
