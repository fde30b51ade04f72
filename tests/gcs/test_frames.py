"""The ground station's framing reader (gcs/frames.py) against pymavlink's own robust parser, on
real pymavlink-packed frames: MAVLink 1 and 2, signed and unsigned, split across datagrams,
truncated, with garbage between frames, and the hostile datagrams of the fuzz campaign."""
from __future__ import annotations

import os

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"
from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.signing import SigningClock, pack_signed, sign_with  # noqa: E402
from fuzz_datagrams import datagrams, random_message  # noqa: E402
from gcs.frames import TIME_BOOT_MS, TIME_USEC, BadData, Decoder, Frame, FrameReader, ids_of  # noqa: E402
from gcs.link import FrameParser  # noqa: E402

KEY = bytes(range(32))
T0 = 1_800_000_000.0


def pymavlink_split(chunks) -> list[tuple]:
    """What pymavlink's robust parser makes of ``chunks`` fed in order: ("ok", frame bytes, sysid,
    compid, msgid) per decoded message, ("bad", bytes) per BAD_DATA / UNKNOWN."""
    mav = M.MAVLink(None)
    mav.robust_parsing = True
    out = []
    for c in chunks:
        for m in mav.parse_buffer(c) or []:
            kind = m.get_type()
            if kind == "BAD_DATA" or kind.startswith("UNKNOWN"):
                out.append(("bad", bytes(m.get_msgbuf())))
            else:
                out.append(("ok", bytes(m.get_msgbuf()), m.get_srcSystem(), m.get_srcComponent(), m.get_msgId()))
    return out


def reader_split(chunks) -> list[tuple]:
    r = FrameReader()
    out = []
    for c in chunks:
        for f in r.feed(c):
            if isinstance(f, Frame):
                out.append(("ok", f.raw, f.sysid, f.compid, f.msgid))
            else:
                assert isinstance(f, BadData) and f.reason
                out.append(("bad", f.raw))
    return out


def v2(msg, sysid=1, compid=1, seq=0) -> bytes:
    mav = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return bytes(msg.pack(mav))


def v1(msg, sysid=1, compid=1) -> bytes:
    return bytes(msg.pack(M.MAVLink(None, srcSystem=sysid, srcComponent=compid), force_mavlink1=True))


def signed(msg, sysid=1, compid=1, t=T0) -> bytes:
    tx = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    sign_with(tx, KEY, 0)
    return pack_signed(msg, tx, SigningClock(), t)


HB = M.MAVLink_heartbeat_message(M.MAV_TYPE_HEXAROTOR, M.MAV_AUTOPILOT_PX4, 128, 4 << 16, M.MAV_STATE_ACTIVE, 3)
ATT = M.MAVLink_attitude_message(123_456, 0.1, -0.2, 0.3, 0.01, 0.02, 0.03)
NVF = M.MAVLink_named_value_float_message(98_765, b"MRG_X", 0.25)
GPS = M.MAVLink_gps_raw_int_message(4_321_000, 6, 473_977_000, 85_455_000, 500_000, 70, 90, 120, 0, 20)
STX = M.MAVLink_statustext_message(M.MAV_SEVERITY_INFO, b"item 2 reached", 0, 0)


def mixed_stream() -> bytes:
    return (v2(HB, 3) + v1(ATT, 4) + signed(NVF, 5) + v2(GPS, 6, 1) + b"\x00garbage\x01" + v2(STX, 7, 190)
            + v1(HB, 8, 1) + bytes([0x55] * 5) + signed(HB, 9, t=T0 + 1) + v2(ATT, 10))


def test_mixed_v1_v2_signed_frames_with_garbage_match_pymavlink_frame_for_frame():
    data = mixed_stream()
    want = pymavlink_split([data])
    got = reader_split([data])
    assert got == want
    assert [g[0] for g in got].count("ok") == 8 and [g[0] for g in got].count("bad") == 2
    assert [g[2] for g in got if g[0] == "ok"] == [3, 4, 5, 6, 7, 8, 9, 10]


@pytest.mark.parametrize("cut", range(1, 120))
def test_a_stream_split_anywhere_across_two_datagrams_matches_pymavlink(cut):
    data = mixed_stream()
    chunks = [data[:cut], data[cut:]]
    assert reader_split(chunks) == pymavlink_split(chunks) == pymavlink_split([data])


def test_byte_by_byte_feed_matches_pymavlink():
    data = mixed_stream()
    chunks = [data[k:k + 1] for k in range(len(data))]
    assert reader_split(chunks) == pymavlink_split(chunks)


def test_truncated_frame_then_frames_consumes_what_its_length_byte_says_as_pymavlink():
    good = v2(ATT, 2)
    for keep in (3, 8, 12, len(good) - 1):
        data = good[:keep] + v2(HB, 2) + v2(NVF, 2) + v1(HB, 2) * 3
        got, want = reader_split([data]), pymavlink_split([data])
        assert got == want, keep
        assert got[0][0] == "bad"           # the truncated frame swallowed the next bytes


def test_bad_crc_unknown_id_and_bad_incompat_flags_are_one_bad_each_and_resync_after_the_frame():
    bad_crc = bytearray(v2(ATT, 2))
    bad_crc[-1] ^= 0xFF
    unknown = bytearray(v2(HB, 2))
    unknown[7:10] = (60_000).to_bytes(3, "little")
    flags = bytearray(v2(HB, 2))
    flags[2] = 0x02
    data = bytes(bad_crc) + v2(HB, 2) + bytes(unknown) + bytes(flags) + v1(ATT, 2)
    got = reader_split([data])
    assert got == pymavlink_split([data])
    assert [g[0] for g in got] == ["bad", "ok", "bad", "bad", "ok"]
    assert got[0][1] == bytes(bad_crc) and got[2][1] == bytes(unknown)


def test_garbage_only_and_trailing_partial_header_wait_for_more():
    r = FrameReader()
    assert r.feed(b"\x01\x02\x03") == [BadData(b"\x01\x02\x03", "bad prefix")]
    assert r.feed(b"\xfd\x09") == [] and r.buffered == 2       # not even the incompat byte yet
    rest = v2(HB, 1)[2:]
    [f] = r.feed(rest)
    assert f.raw == v2(HB, 1) and r.buffered == 0


def test_frame_header_accessors_and_time_fields_equal_the_decoded_message():
    dec = Decoder()
    for raw in (v2(ATT, 4, 7), v1(ATT, 4, 7), signed(NVF, 5), v2(GPS, 6), v2(HB, 3), v1(GPS, 6), v2(STX, 7)):
        [f] = FrameReader().feed(raw)
        m = dec.decode(f)
        assert (f.get_type(), f.get_srcSystem(), f.get_srcComponent(), f.get_msgId()) == \
            (m.get_type(), m.get_srcSystem(), m.get_srcComponent(), m.get_msgId())
        assert f.get_msgbuf() == bytes(m.get_msgbuf()) == raw
        assert f.time_boot_ms == getattr(m, "time_boot_ms", None)
        assert f.time_usec == getattr(m, "time_usec", None)
        assert f.signed == (raw[0] == 0xFD and bool(raw[2] & 1))
    assert FrameReader().feed(v2(ATT))[0].time_boot_ms == 123_456
    assert FrameReader().feed(v2(GPS))[0].time_usec == 4_321_000


def test_time_fields_of_every_message_that_has_one_read_as_pymavlink_decodes_them():
    """Every common.xml message with time_boot_ms / time_usec, random field values, MAVLink 2 (and
    1 where the id fits): the wire offsets of the table are pymavlink's (truncated payloads too)."""
    rng = np.random.default_rng(7)
    dec = Decoder()
    ids = sorted(set(TIME_BOOT_MS) | set(TIME_USEC))
    assert ids_of({"ATTITUDE", "SYSTEM_TIME", "GPS_RAW_INT"}) <= set(ids) and len(ids) > 50
    checked = 0
    for mid in ids:
        cls = M.mavlink_map[mid]
        for _ in range(4):
            msg = random_message(rng, 1, cls)
            if rng.random() < 0.5:                     # small times: payload truncation drops zeros
                for field in ("time_boot_ms", "time_usec"):
                    if hasattr(msg, field):
                        setattr(msg, field, int(rng.integers(0, 256)))
            frames = [v2(msg)] + ([v1(msg)] if mid < 256 else [])
            for raw in frames:
                [f] = FrameReader().feed(raw)
                m = dec.decode(f)
                assert f.time_boot_ms == getattr(m, "time_boot_ms", None), (cls.msgname, raw.hex())
                assert f.time_usec == getattr(m, "time_usec", None), (cls.msgname, raw.hex())
                checked += 1
    assert checked > 300


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_hostile_datagrams_of_the_fuzz_campaign_split_as_pymavlink_splits_them(seed):
    """2000 fuzz datagrams (random bytes, foreign frames of every message, mangled and truncated
    frames, lying lengths, wrong-key signatures, concatenations, 4-60 KB blobs) fed as one stream,
    the reader's frames and bad runs are pymavlink's, byte for byte, and decode to the same fields."""
    rng = np.random.default_rng(seed)
    gen = datagrams(rng, 1, wrong_key=bytes(range(1, 33)))
    chunks = [next(gen).data for _ in range(2000)]
    got, want = reader_split(chunks), pymavlink_split(chunks)
    assert got == want
    assert sum(1 for g in got if g[0] == "ok") > 1000 and sum(1 for g in got if g[0] == "bad") > 500


def test_link_parser_decodes_only_the_wanted_ids_and_counts_bad_frames():
    p = FrameParser()
    data = v2(HB, 2) + b"junk" + v2(ATT, 2) + signed(NVF, 2)
    ids = ids_of({"ATTITUDE"})
    out = p.parse(data, lambda f: f.msgid in ids)
    assert [type(m).__name__ for m in out] == ["Frame", "MAVLink_attitude_message", "Frame"]
    assert out[1].roll == pytest.approx(0.1) and p.bad_frames == 1
    full = FrameParser().parse(data)
    assert [m.get_type() for m in full] == ["HEARTBEAT", "ATTITUDE", "NAMED_VALUE_FLOAT"]
    assert all(not isinstance(m, Frame) for m in full)
