"""UDP MAVLink 2 link from the ground station to one or more vehicles (thin shell, wall time).

Vehicle sysid s listens for ground stations at ``host:gcs_port_base + (s - 1)`` (GROUND_LINK.md,
PX4's 18570 + i) and answers whoever talks to it, so the GCS sends from one ephemeral local
port. Datagrams are split into frames by gcs/frames.py (as pymavlink's robust parser splits
them); frames that do not parse (bad CRC, unknown id, bad incompat flags, bytes between frames)
are dropped and counted in ``bad_frames``. ``recv(timeout_s, wants)`` decodes with pymavlink
only the frames for which ``wants(frame)`` is true (None: all); the others come back undecoded as
``gcs.frames.Frame`` (header accessors and time fields), so a command that reads a few kinds
pays for those alone. Time is ``time.monotonic()`` [s]: the sans-I/O clients get it as ``now_s``.

Signing (``signing_key``): every frame sent is MAVLink 2 signed (link id 0, timestamps from the
wall clock, never going back: contracts/ground/signing.py), and a received frame counts only if
it verifies with the same key (RADIO_STATUS also unsigned), as MAVProxy does with a key: a forged
COMMAND_ACK or PARAM_VALUE from elsewhere is not believed. Refused frames are counted per
system id (``refused``), so a command that times out can say that the vehicle sends unsigned
frames, i.e. has no key.

``drive`` runs any set of sans-I/O clients (gcs/mission_client.py, command_client.py,
param_client.py: ``handle(msg, now_s)``, ``tick(now_s)`` -> Step, ``result`` once done)
concurrently, one per vehicle, until each has a result; the clients' own timeouts and
retries bound it, and ``limit_s`` is the backstop.
"""
from __future__ import annotations

import math
import select
import socket
import struct
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Protocol

from contracts.ground.dialect import Message, mavlink2
from contracts.ground.signing import SigningClock, SigningVerifier, Verdict, pack_signed, sign_with
from contracts.ground.step import Step
from gcs.frames import Decoder, Frame, FrameReader
from gcs.mission_client import GCS_COMPID, GCS_SYSID

DEFAULT_HOST = "127.0.0.1"
DEFAULT_GCS_PORT_BASE = 18570
#: GCS heartbeat period [s] (MAVLink: 1 Hz)
HEARTBEAT_PERIOD_S = 1.0
#: receive buffer asked for [bytes] (the kernel caps it at net.core.rmem_max)
RCVBUF_BYTES = 1 << 20


def gcs_heartbeat() -> Message:
    """A ground station's HEARTBEAT: type GCS (6), autopilot INVALID (8)."""
    return mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                              mavlink2.MAV_STATE_ACTIVE, 3)


class Signer:
    """Packs messages as one MAVLink identity, signed when a key is given."""

    def __init__(self, sysid: int, compid: int, key: bytes | None = None, link_id: int = 0) -> None:
        self.tx = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        sign_with(self.tx, key, link_id)
        self.clock = SigningClock()

    def pack(self, msg: Message) -> bytes:
        return pack_signed(msg, self.tx, self.clock, time.time())


class Client(Protocol):
    result: object

    def handle(self, msg: Message, now_s: float) -> Step: ...

    def tick(self, now_s: float) -> Step: ...


class FrameParser:
    """Frames of the datagrams from one peer; counts the bytes that are not frames (``bad_frames``)."""

    def __init__(self) -> None:
        self._reader = FrameReader()
        self._decoder = Decoder()
        self.bad_frames = 0

    def frames(self, data: bytes) -> list[Frame]:
        """The whole, CRC-correct frames completed by ``data`` (undecoded)."""
        out = []
        for f in self._reader.feed(data):
            if isinstance(f, Frame):
                out.append(f)
            else:
                self.bad_frames += 1
        return out

    def decode(self, frame: Frame) -> Message | None:
        """``frame`` decoded by pymavlink; None (counted bad) if pymavlink refuses it."""
        try:
            return self._decoder.decode(frame)
        except (mavlink2.MAVError, struct.error):
            self.bad_frames += 1
            return None

    def parse(self, data: bytes, wants: Callable[[Frame], bool] | None = None) -> list[Message | Frame]:
        """Frames of ``data``: decoded when ``wants(frame)`` (None: every frame), else as they are."""
        out: list[Message | Frame] = []
        for f in self.frames(data):
            if wants is None or wants(f):
                m = self.decode(f)
                if m is not None:
                    out.append(m)
            else:
                out.append(f)
        return out


class GcsLink:
    """One UDP socket talking to vehicles ``sysids``; replies are matched by MAVLink source."""

    def __init__(self, sysids: Iterable[int], host: str = DEFAULT_HOST,
                 gcs_port_base: int = DEFAULT_GCS_PORT_BASE, sysid: int = GCS_SYSID,
                 compid: int = GCS_COMPID, signing_key: bytes | None = None) -> None:
        self.sysids = tuple(sysids)
        self.addr = {s: (host, gcs_port_base + s - 1) for s in self.sysids}
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)   # a fleet's telemetry, batched
        self.sock.bind((host if host.startswith("127.") else "", 0))   # loopback stays loopback
        self.sock.setblocking(False)
        self._signer = Signer(sysid, compid, signing_key)
        self._verifier = SigningVerifier(signing_key) if signing_key is not None else None
        self.signed = signing_key is not None
        self.refused: Counter = Counter()            # sysid -> frames refused by the key
        self.unsigned_from: Counter = Counter()      # sysid -> unsigned frames among them
        self._parsers: dict[tuple[str, int], FrameParser] = {}
        self.received = 0
        self.heard: set[int] = set()                 # system ids that sent any frame (verified or not)
        self._next_heartbeat_s = 0.0

    @property
    def bad_frames(self) -> int:
        return sum(p.bad_frames for p in self._parsers.values())

    def send(self, sysid: int, msgs: Iterable[Message]) -> None:
        for m in msgs:
            try:
                self.sock.sendto(self._signer.pack(m), self.addr[sysid])
            except OSError:
                pass          # nobody there (ICMP unreachable): the client's timeout reports it

    def heartbeat(self, now_s: float) -> None:
        """Send the GCS heartbeat to every vehicle once per HEARTBEAT_PERIOD_S."""
        if now_s >= self._next_heartbeat_s:
            self._next_heartbeat_s = now_s + HEARTBEAT_PERIOD_S
            for s in self.sysids:
                self.send(s, (gcs_heartbeat(),))

    def recv(self, timeout_s: float, wants: Callable[[Frame], bool] | None = None) -> list[Message | Frame]:
        """Messages that arrive within ``timeout_s`` [s] (all queued ones after the first); those
        ``wants`` declines (None: decode all) as undecoded ``Frame``s."""
        out: list[Message | Frame] = []
        ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        if not ready:
            return out
        for _ in range(1024):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:       # ICMP port unreachable from a previous send
                continue
            parser = self._parsers.get(addr) or self._parsers.setdefault(addr, FrameParser())
            msgs = parser.parse(data, wants)
            if msgs:
                self.heard.update(m.get_srcSystem() for m in msgs)
            if self._verifier is not None:
                msgs = [m for m in msgs if self._accept(m)]
            self.received += len(msgs)
            out.extend(msgs)
        return out

    def _accept(self, m: Message | Frame) -> bool:
        verdict = self._verifier.check(bytes(m.get_msgbuf()), time.time())
        if verdict.passes:
            return True
        self.refused[m.get_srcSystem()] += 1
        if verdict is Verdict.UNSIGNED:
            self.unsigned_from[m.get_srcSystem()] += 1
        return False

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> "GcsLink":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class Session:
    """One client driving one vehicle: ``start`` is called with now_s and returns the first Step."""

    sysid: int
    client: Client
    start: Callable[[float], Step]


def drive(link: GcsLink, sessions: Iterable[Session], limit_s: float = 120.0,
          on_message: Callable[[Message], None] | None = None,
          no_answer_s: float | None = None) -> Mapping[int, object]:
    """Run every session until its client has a result; {sysid: result}. After ``limit_s`` [s]
    the unfinished ones are missing from the answer (the caller reports them as timed out);
    so are, after ``no_answer_s`` [s] (None: never), those whose vehicle sent nothing at all
    (not in ``link.heard``): nothing is listening there, more retries would not change that."""
    sessions = list(sessions)
    now = time.monotonic()
    end = now + limit_s
    give_up_silent = now + no_answer_s if no_answer_s is not None else math.inf
    link.heartbeat(now)
    by_sysid: dict[int, Session] = {s.sysid: s for s in sessions}
    done: dict[int, object] = {}
    for s in sessions:
        link.send(s.sysid, s.start(now).messages)
    while len(done) < len(sessions) and now < end:
        if now >= give_up_silent:
            live = [s for s in sessions if s.sysid in done or s.sysid in link.heard]
            if len(live) < len(sessions):
                sessions = live
                if len(done) == len(sessions):
                    break
        for msg in link.recv(0.02):
            if on_message is not None:
                on_message(msg)
            s = by_sysid.get(msg.get_srcSystem())
            if s is not None and s.sysid not in done:
                link.send(s.sysid, s.client.handle(msg, time.monotonic()).messages)
        now = time.monotonic()
        link.heartbeat(now)
        for s in sessions:
            if s.sysid in done:
                continue
            link.send(s.sysid, s.client.tick(now).messages)
            if s.client.result is not None:
                done[s.sysid] = s.client.result
    return done
