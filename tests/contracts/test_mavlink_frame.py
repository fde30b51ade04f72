"""contracts/mavlink_frame.py against independent truths: the CRC-16/MCRF4XX check value of the
CRC catalogue and a bit-by-bit implementation written here from the polynomial, and pymavlink's
own framing (pack and parse) of the same messages, signed frames included."""
from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from contracts.mavlink_frame import Frame, FrameError, FrameParser, clean_frames, encode_frame, x25_crc  # noqa: E402


def _crc_bitwise(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX: reflected polynomial 0x8408 (x^16 + x^12 + x^5 + 1), init 0xFFFF, no final xor."""
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


def _messages():
    return [mav.MAVLink_heartbeat_message(13, 0, 0x81, 4 << 16, 4, 3),
            mav.MAVLink_attitude_message(123_456, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0),   # trailing zeros truncated
            mav.MAVLink_odometry_message(5_000_000, 1, 8, 1.0, -2.0, 3.0, [1.0, 0.0, 0.0, 0.0], 0.5, 0.25, -0.125,
                                         0.01, 0.02, 0.03, [float("nan")] * 21, [float("nan")] * 21, 0, 0, 0),
            mav.MAVLink_named_value_int_message(42, b"TICKS", 7),
            mav.MAVLink_debug_float_array_message(9, b"BUS_SEQ", 0, [0.0] * 58)]           # all-zero tail


def _packed(msg, seq: int, sysid: int, compid: int) -> bytes:
    tx = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    tx.seq = seq
    return bytes(msg.pack(tx))


def test_crc_is_crc16_mcrf4xx():
    assert x25_crc(b"123456789") == 0x6F91                      # the catalogue's check value
    for n in (0, 1, 2, 31, 255, 1000):
        data = np.random.default_rng(n).integers(0, 256, n, dtype=np.uint8).tobytes()
        assert x25_crc(data) == _crc_bitwise(data)
        assert x25_crc(data[n // 3:], x25_crc(data[:n // 3])) == _crc_bitwise(data)   # continued


@pytest.mark.parametrize("k", range(5))
def test_encoded_frames_are_byte_for_byte_pymavlinks(k):
    msg = _messages()[k]
    ref = _packed(msg, 200 + k, 7, 25)
    full = ref[10:10 + ref[1]] + bytes(type(msg).unpacker.size - ref[1])   # the payload before truncation
    assert encode_frame(msg.get_msgId(), full, 200 + k, 7, 25) == ref


def test_the_parser_reads_pymavlinks_frames_fed_a_byte_at_a_time():
    stream = b"".join(_packed(m, s, 3, 1) for s, m in enumerate(_messages()))
    parser, got = FrameParser(), []
    for b in stream:
        got += parser.feed(bytes([b]))
    assert parser.buffered == 0
    assert [f.msg_id for f in got] == [m.get_msgId() for m in _messages()]
    assert all(isinstance(f, Frame) and (f.sysid, f.compid) == (3, 1) for f in got)
    assert [f.seq for f in got] == list(range(5))
    for f, m in zip(got, _messages()):
        assert f.padded(type(m).unpacker.size) == bytes(m.pack(mav.MAVLink(None)))[10:-2].ljust(
            type(m).unpacker.size, b"\0")
    assert clean_frames(stream) == got


def test_signed_frames_are_parsed_with_the_signature_skipped():
    tx = mav.MAVLink(None, srcSystem=4, srcComponent=1)
    tx.signing.secret_key = bytes(range(32))
    tx.signing.sign_outgoing = True
    tx.signing.timestamp = 1_000_000
    signed = b"".join(bytes(m.pack(tx)) for m in _messages()[:2])
    assert signed[2] & 0x01                                     # incompat flag: signed
    got = FrameParser().feed(signed + _packed(_messages()[3], 9, 4, 1))
    assert [f.msg_id for f in got] == [0, 30, 252]
    assert clean_frames(signed) is None                         # the fast path takes unsigned frames only


def test_garbage_crc_errors_and_unknown_ids_are_reported_not_skipped():
    good = _packed(_messages()[3], 1, 2, 1)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    unknown = bytearray(good)
    unknown[7:10] = (60_000).to_bytes(3, "little")              # no such message in common.xml
    out = FrameParser().feed(b"\x01\x02\x03" + bytes(bad_crc) + bytes(unknown) + good)
    errors = [x for x in out if isinstance(x, FrameError)]
    assert errors[0] == FrameError("3 bytes that are not MAVLink 2 (first byte 0x01)", 3)
    assert errors[1].reason == "CRC mismatch on message id 252" and errors[1].n_bytes == len(good)
    assert errors[2].reason == "unknown message id 60000" and errors[2].n_bytes == len(good)
    frames = [x for x in out if isinstance(x, Frame)]
    assert len(frames) == 1 and frames[0].msg_id == 252 and frames[0].seq == 1
    assert sum(e.n_bytes for e in errors) + len(good) == 3 + 3 * len(good)   # every byte accounted for
    for data in (bytes(bad_crc), bytes(unknown), good[:-1], b"\x00" + good):
        assert clean_frames(data) is None


def test_an_incomplete_frame_waits_for_the_rest():
    good = _packed(_messages()[1], 5, 1, 1)
    p = FrameParser()
    assert p.feed(good[:-3]) == [] and p.buffered == len(good) - 3
    (f,) = p.feed(good[-3:])
    assert f.msg_id == 30 and p.buffered == 0 and f.payload == good[10:-2]
