"""The ``.tlog`` format: records of an 8-byte big-endian stamp [us] + one raw MAVLink frame (pure).

docs/protocols.md §8: a plain concatenation of records, no file header; pymavlink's
``mavutil.mavlink_connection(path)``, MAVProxy's mavlogdump.py and MAVExplorer read it.

Stamps (hexafleet convention, reproducible): ``TLOG_EPOCH_US`` (2026-01-01T00:00:00Z) plus the
vehicle's sim time (see ``gcs/tlog_stamps.py``), never the wall clock. The wall clock of each
record goes to a side file ``<log>.wall`` instead: one 8-byte big-endian unsigned
microseconds-since-1970 value per record, in record order (record k of the tlog <-> entry k).

Crash safety: each record (or batch of records, ``write_batch``) is written with one ``write``
call on an unbuffered file, so a killed writer leaves at most the record being written
incomplete; ``read_records`` stops at the last whole record.

SETUP_SIGNING (256) frames are stored with the 32-byte secret key zeroed and the CRC
recomputed, so the frame still parses but the key never reaches a log.
"""
from __future__ import annotations

import signal
import struct
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from pymavlink.generator.mavcrc import x25crc

from contracts.ground.dialect import mavlink2

#: 2026-01-01T00:00:00Z in microseconds since the Unix epoch.
TLOG_EPOCH_US = 1_767_225_600 * 1_000_000
STAMP = struct.Struct(">Q")
WALL_SUFFIX = ".wall"

_MAGIC_V2, _MAGIC_V1 = 0xFD, 0xFE
_V2_HEADER, _V1_HEADER = 10, 6
_SIGNATURE_LEN = 13
_SETUP_SIGNING = mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING
#: SETUP_SIGNING wire payload: initial_timestamp u64, target_system, target_component, secret_key[32]
_KEY_OFFSET, _KEY_LEN = 10, 32


def frame_length(buf: bytes, start: int = 0) -> int | None:
    """Length [bytes] of the MAVLink frame starting at ``buf[start]``; None if not a frame start
    or the header is incomplete."""
    if len(buf) - start < 2:
        return None
    magic, plen = buf[start], buf[start + 1]
    if magic == _MAGIC_V2:
        if len(buf) - start < 3:
            return None
        signed = buf[start + 2] & 0x01
        return _V2_HEADER + plen + 2 + (_SIGNATURE_LEN if signed else 0)
    if magic == _MAGIC_V1:
        return _V1_HEADER + plen + 2
    return None


def mask_signing_key(frame: bytes) -> bytes:
    """``frame`` with SETUP_SIGNING's secret key zeroed and its CRC recomputed; other frames as is."""
    if len(frame) < _V2_HEADER + 2 or frame[0] != _MAGIC_V2:
        return frame
    msgid = frame[7] | frame[8] << 8 | frame[9] << 16
    if msgid != _SETUP_SIGNING:
        return frame
    plen = frame[1]
    payload = bytearray(frame[_V2_HEADER:_V2_HEADER + plen])
    for k in range(_KEY_OFFSET, min(plen, _KEY_OFFSET + _KEY_LEN)):
        payload[k] = 0
    crc = x25crc(frame[1:_V2_HEADER] + bytes(payload))
    crc.accumulate(bytes((mavlink2.MAVLink_setup_signing_message.crc_extra,)))
    tail = frame[_V2_HEADER + plen + 2:]
    return frame[:_V2_HEADER] + bytes(payload) + struct.pack("<H", crc.crc) + tail


def encode_record(stamp_us: int, frame: bytes) -> bytes:
    """One tlog record: 8-byte big-endian ``stamp_us`` then the (masked) frame."""
    return STAMP.pack(stamp_us) + mask_signing_key(frame)


_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def hold_stop_signals() -> bool:
    """Block SIGINT / SIGTERM in this thread (POSIX main thread); False where that is not possible.
    Pass the answer to ``release_stop_signals``."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        return False
    signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    return True


def release_stop_signals(held: bool) -> None:
    """Unblock what ``hold_stop_signals`` blocked (a pending signal is delivered now)."""
    if held:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)


class TlogWriter:
    """Appends records to ``path`` and wall stamps to ``path + '.wall'``, each flushed at once."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._f: BinaryIO = open(self.path, "ab", buffering=0)
        self._wall: BinaryIO = open(str(self.path) + WALL_SUFFIX, "ab", buffering=0)
        self.records = 0

    def write(self, stamp_us: int, frame: bytes, wall_us: int, hold_signals: bool = True) -> None:
        """Write one record (stamp [us] since 1970, raw frame) and its wall time [us since 1970].
        SIGINT / SIGTERM are held for the two writes (delivered right after), so a logger stopped by
        them never leaves a record without its wall stamp; ``hold_signals=False`` when the caller
        already holds them (``hold_stop_signals`` around a batch of records)."""
        held = hold_stop_signals() if hold_signals else False
        try:
            self._f.write(encode_record(stamp_us, frame))
            self._wall.write(STAMP.pack(wall_us))
            self.records += 1
        finally:
            release_stop_signals(held)

    def write_batch(self, records: list[tuple[int, bytes, int]]) -> None:
        """Write (stamp [us], raw frame, wall [us]) records in order with one write per file; the
        caller holds SIGINT / SIGTERM (``hold_stop_signals``) over the call."""
        if records:
            self._f.write(b"".join([encode_record(stamp, frame) for stamp, frame, _ in records]))
            self._wall.write(b"".join([STAMP.pack(wall) for _, _, wall in records]))
            self.records += len(records)

    def close(self) -> None:
        self._f.close()
        self._wall.close()

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def iter_records(data: bytes) -> Iterator[tuple[int, bytes]]:
    """(stamp_us, frame) for every whole record of ``data``; stops at a partial or corrupt tail."""
    pos = 0
    while pos + STAMP.size <= len(data):
        n = frame_length(data, pos + STAMP.size)
        if n is None or pos + STAMP.size + n > len(data):
            return
        (stamp,) = STAMP.unpack_from(data, pos)
        yield stamp, data[pos + STAMP.size:pos + STAMP.size + n]
        pos += STAMP.size + n


def read_records(path: str | Path) -> list[tuple[int, bytes]]:
    """All whole records of the tlog at ``path``."""
    return list(iter_records(Path(path).read_bytes()))


def read_wall_us(path: str | Path) -> list[int]:
    """Wall stamps [us since 1970] from ``<path>.wall`` (empty if the side file is missing)."""
    side = Path(str(path) + WALL_SUFFIX)
    if not side.exists():
        return []
    data = side.read_bytes()
    return [STAMP.unpack_from(data, k)[0] for k in range(0, len(data) - STAMP.size + 1, STAMP.size)]
