"""``hexa-gcs log``: one ``.tlog`` per vehicle from the GCS telemetry port (thin shell, wall time).

Listens on UDP ``listen_host:listen_port`` (default 14550, where every vehicle's GCS link sends,
GROUND_LINK.md). For each vehicle system id s it writes ``vehicle-<s>.tlog`` (records: stamp +
raw frame as received, gcs/tlog.py) and ``vehicle-<s>.tlog.wall`` (wall clock per record, when
the record's datagram was handled).
Stamps are TLOG_EPOCH_US + the vehicle's latest sim time (gcs/tlog_stamps.py).

It answers each vehicle with a 1 Hz GCS heartbeat (so the vehicle keeps streaming to it; with
``heartbeat=False`` it sends none and so never counts as a ground station for a vehicle's
link-loss failsafe) and downloads the vehicle's plan on its first heartbeat and whenever MISSION_CURRENT's ``total``
changes, so the plan's MISSION_ITEM_INT frames are in the log for ``hexa-gcs report``. Its
MAVLink identity is 255/MAV_COMP_ID_LOG (155), not the 255/190 of ``hexa-gcs upload``, so an
upload running at the same time never takes the logger's answers for its own. With a signing
key it signs what it sends and acts (plan downloads, heartbeats) only on frames that verify with
it; what it logs is every frame as it came, signature and all (the key itself is never written).

Cost: datagrams are split into frames by the pure framing reader (gcs/frames.py, the frames
pymavlink's robust parser would decode, no payload decoding); a record's stamp reads the frame's
``time_boot_ms`` / ``time_usec`` at its wire offset. Only the frames it acts on from a vehicle's
autopilot component (``ACTS_ON``: HEARTBEAT, MISSION_CURRENT and what a plan download reads) are
decoded by pymavlink; with a key, every autopilot frame is verified first (a refused one is
logged, never acted on).
``run`` receives in steps at least BATCH_S apart (the socket buffer holds a fleet's datagrams
meanwhile); a step's records go to each vehicle's files with one write per file, SIGINT /
SIGTERM held until they are written.
"""
from __future__ import annotations

import select
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

from contracts.ground.dialect import mavlink2
from contracts.ground.signing import SigningVerifier
from gcs.frames import Frame, ids_of
from gcs.link import HEARTBEAT_PERIOD_S, RCVBUF_BYTES, FrameParser, Signer, gcs_heartbeat
from gcs.mission_client import GCS_SYSID, READS as MISSION_READS, ClientState, MissionClient
from gcs.tlog import TlogWriter, hold_stop_signals, release_stop_signals
from gcs.tlog_stamps import Stamper

LOGGER_COMPID = mavlink2.MAV_COMP_ID_LOG
DEFAULT_LISTEN_PORT = 14550
#: shortest time between two receive steps [s] (telemetry waits in the socket buffer meanwhile)
BATCH_S = 0.02
#: message ids the logger decodes and acts on (from a vehicle's autopilot component, verified when keyed)
ACTS_ON = ids_of({"HEARTBEAT", "MISSION_CURRENT"} | MISSION_READS)


@dataclass
class _VehicleLog:
    sysid: int
    writer: TlogWriter
    addr: tuple[str, int]
    stamper: Stamper = field(default_factory=Stamper)
    client: MissionClient | None = None
    downloaded_total: int | None = None     # MISSION_CURRENT total of the last started download
    next_heartbeat_s: float = 0.0
    downloads: int = 0
    pending: list = field(default_factory=list)   # (stamp, frame, wall) records of this step, not yet written


class FleetLogger:
    def __init__(self, out_dir: str | Path, listen_host: str = "127.0.0.1",
                 listen_port: int = DEFAULT_LISTEN_PORT, signing_key: bytes | None = None,
                 heartbeat: bool = True) -> None:
        self.heartbeat = heartbeat
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
        self.sock.bind((listen_host, listen_port))
        self.sock.setblocking(False)
        self._signer = Signer(GCS_SYSID, LOGGER_COMPID, signing_key)
        self._verifier = SigningVerifier(signing_key) if signing_key is not None else None
        self._parsers: dict[tuple[str, int], FrameParser] = {}
        self.vehicles: dict[int, _VehicleLog] = {}

    @property
    def bad_frames(self) -> int:
        return sum(p.bad_frames for p in self._parsers.values())

    def path(self, sysid: int) -> Path:
        return self.out_dir / f"vehicle-{sysid}.tlog"

    def _send(self, v: _VehicleLog, msgs) -> None:
        for m in msgs:
            try:
                self.sock.sendto(self._signer.pack(m), v.addr)
            except OSError:
                pass

    def _vehicle(self, sysid: int, addr: tuple[str, int]) -> _VehicleLog:
        v = self.vehicles.get(sysid)
        if v is None:
            v = _VehicleLog(sysid, TlogWriter(self.path(sysid)), addr)
            self.vehicles[sysid] = v
        v.addr = addr
        return v

    def _download(self, v: _VehicleLog, now_s: float, total: int | None) -> None:
        if v.client is not None and v.client.state is not ClientState.IDLE:
            return                   # one at a time; a later MISSION_CURRENT re-triggers
        v.client = MissionClient(v.sysid, sysid=GCS_SYSID, compid=LOGGER_COMPID)
        v.downloaded_total = total
        v.downloads += 1
        self._send(v, v.client.start_download(now_s).messages)

    def _on_frame(self, v: _VehicleLog, parser: FrameParser, frame: Frame, now_s: float) -> None:
        raw = frame.raw
        v.pending.append((v.stamper.stamp(frame), raw, time.time_ns() // 1000))
        if frame.compid != 1:
            return
        if self._verifier is not None and not self._verifier.check(raw, time.time()).passes:
            return                   # logged as it came, but not believed (a forged plan item, say)
        if frame.msgid not in ACTS_ON:
            return
        msg = parser.decode(frame)
        if msg is None:
            return
        kind = msg.get_type()
        if kind == "HEARTBEAT" and v.downloads == 0:
            v.next_heartbeat_s = 0.0
            self._download(v, now_s, None)
        elif kind == "MISSION_CURRENT" and getattr(msg, "total", None) is not None \
                and v.downloaded_total != msg.total:
            self._download(v, now_s, msg.total)
        if v.client is not None:
            self._send(v, v.client.handle(msg, now_s).messages)
            self._settle(v)

    @staticmethod
    def _settle(v: _VehicleLog) -> None:
        """After a download ended: remember the plan size (ok) or force a retry (failed)."""
        r = v.client.result if v.client is not None else None
        if r is None:
            return
        v.downloaded_total = len(r.items) if r.ok else -1   # -1: the next MISSION_CURRENT tries again

    def step(self, timeout_s: float) -> None:
        """Receive for up to ``timeout_s`` [s], log, answer heartbeats, drive plan downloads."""
        ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        now = time.monotonic()
        if ready:
            held = hold_stop_signals()        # SIGINT / SIGTERM wait for the batch: no record without its wall stamp
            try:
                for _ in range(1024):
                    try:
                        data, addr = self.sock.recvfrom(65535)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        continue
                    parser = self._parsers.get(addr) or self._parsers.setdefault(addr, FrameParser())
                    for frame in parser.frames(data):
                        self._on_frame(self._vehicle(frame.sysid, addr), parser, frame, now)
            finally:
                for v in self.vehicles.values():      # the step's records, one write per file
                    if v.pending:
                        v.writer.write_batch(v.pending)
                        v.pending = []
                release_stop_signals(held)
        for v in self.vehicles.values():
            if self.heartbeat and now >= v.next_heartbeat_s:
                v.next_heartbeat_s = now + HEARTBEAT_PERIOD_S
                self._send(v, (gcs_heartbeat(),))
            if v.client is not None:
                self._send(v, v.client.tick(now).messages)
                self._settle(v)

    def run(self, duration_s: float | None) -> None:
        """Log until ``duration_s`` [s] of wall time has passed (None: until interrupted). Steps
        are at least BATCH_S apart, so the datagrams of 16 vehicles come in batches, not one
        wake-up each (the socket buffer holds them meanwhile)."""
        end = None if duration_s is None else time.monotonic() + duration_s
        while end is None or time.monotonic() < end:
            t = time.monotonic()
            self.step(0.05 if end is None else max(0.0, min(0.05, end - t)))
            now = time.monotonic()
            rest = min(BATCH_S - (now - t), end - now) if end is not None else BATCH_S - (now - t)
            if rest > 0:
                time.sleep(rest)

    def close(self) -> None:
        for v in self.vehicles.values():
            v.writer.close()
        self.sock.close()
