"""MAVLink 2 signing, sans-I/O (contracts/ground/signing.py) against independent computations and
against pymavlink's own signer and checker: key derivation as MAVProxy, key-file rules, frames
interchangeable both ways, and the acceptance rules (bad signature, replay, one-minute window for a
new stream, RADIO_STATUS unsigned, independent streams, signature checked before the timestamp)."""
from __future__ import annotations

import hashlib
import struct
from datetime import datetime, timedelta, timezone

import pytest

from contracts.config_error import ConfigError
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.signing import (SigningClock, SigningVerifier, Verdict, key_from_passphrase, pack_signed,
                                      read_key_file, sign_with)

PASS = "hexafleet-test-passphrase"
KEY = hashlib.sha256(PASS.encode("ascii")).digest()      # MAVProxy's passphrase_to_key, by hand
OTHER = hashlib.sha256(b"not the key").digest()
NOW = 1_767_225_600.25          # 2026-01-01T00:00:00.25Z, a Unix time [s]
EPOCH = datetime(2015, 1, 1, tzinfo=timezone.utc)


def ts_of(unix_s: float) -> int:
    """Signing timestamp [10 us since 2015-01-01T00:00:00Z] computed without the module."""
    return (datetime.fromtimestamp(unix_s, timezone.utc) - EPOCH) // timedelta(microseconds=10)


def pymav_signed(msg, key: bytes, ts: int, sysid: int = 255, compid: int = 190, link_id: int = 0) -> bytes:
    """``msg`` packed and signed by pymavlink's own signer with timestamp ``ts``."""
    tx = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    tx.signing.secret_key = key
    tx.signing.sign_outgoing = True
    tx.signing.link_id = link_id
    tx.signing.timestamp = ts
    return bytes(msg.pack(tx))


def unsigned(msg, sysid: int = 255, compid: int = 190) -> bytes:
    return bytes(msg.pack(M.MAVLink(None, srcSystem=sysid, srcComponent=compid)))


def param_set(value: float = 1.5):
    return M.MAVLink_param_set_message(1, 1, b"POS_DIST_ACC", value, M.MAV_PARAM_TYPE_REAL32)


def heartbeat():
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3)


def radio_status():
    return M.MAVLink_radio_status_message(200, 190, 100, 90, 80, 0, 0)


# ----------------------------------------------------------------------------- keys and key files

def test_key_is_sha256_of_the_ascii_passphrase_as_mavproxy():
    assert key_from_passphrase(PASS) == KEY and len(KEY) == 32
    # MAVProxy's own rule (modules/mavproxy_signing.py passphrase_to_key), when it is installed
    mp = pytest.importorskip("MAVProxy.modules.mavproxy_signing")
    assert mp.SigningModule.passphrase_to_key(None, PASS) == KEY
    assert key_from_passphrase("a") != key_from_passphrase("b")


@pytest.mark.parametrize("text", [f"{PASS}\n", f"  {PASS} \t\nsecond line ignored\n", f"{PASS}", f"{PASS}\r\n"])
def test_key_file_is_its_first_line_stripped(tmp_path, text):
    p = tmp_path / "key"
    p.write_bytes(text.encode())
    assert read_key_file(p) == KEY
    assert read_key_file(str(p)) == KEY


def _one_line_config_error(fn) -> str:
    with pytest.raises(ConfigError) as info:
        fn()
    msg = str(info.value)
    assert msg and "\n" not in msg, msg
    return msg


@pytest.mark.parametrize("content, needle", [
    (b"", "empty"), (b"\n\n", "empty"), (b"   \t \n", "empty"),
    ("pässwort\n".encode(), "ASCII"), ("\u00e9t\u00e9\nascii\n".encode(), "ASCII"),
    (b"\xff\xfe\x00bad", "cannot read"),
])
def test_key_file_errors_are_one_line_config_errors(tmp_path, content, needle):
    p = tmp_path / "key"
    p.write_bytes(content)
    msg = _one_line_config_error(lambda: read_key_file(p))
    assert needle in msg and str(p) in msg, msg


def test_missing_key_file_and_bad_passphrases_are_one_line_config_errors(tmp_path):
    missing = tmp_path / "nope" / "key"
    msg = _one_line_config_error(lambda: read_key_file(missing))
    assert "not found" in msg and str(missing) in msg
    assert "empty" in _one_line_config_error(lambda: key_from_passphrase(""))
    assert "ASCII" in _one_line_config_error(lambda: key_from_passphrase("clé"))
    assert "32 bytes" in _one_line_config_error(lambda: SigningVerifier(b"short"))


# ----------------------------------------------------------------------------- interchange with pymavlink

def test_frames_signed_by_pymavlink_verify():
    t = ts_of(NOW)
    for k, msg in enumerate((param_set(), heartbeat(),
                             M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))):
        v = SigningVerifier(KEY)
        frame = pymav_signed(msg, KEY, t + k, link_id=k)
        assert frame[2] & 0x01 and frame[-13] == k
        assert v.check(frame, NOW) is Verdict.ACCEPTED
        assert v.streams == {(255, 190, k): t + k} and v.newest_ts == t + k


def test_frames_packed_by_pack_signed_verify_under_pymavlink():
    tx = M.MAVLink(None, srcSystem=255, srcComponent=190)
    sign_with(tx, KEY, 7)
    clock = SigningClock()
    frames = [pack_signed(param_set(0.5 + k), tx, clock, NOW) for k in range(3)]
    # the wire layout by hand: flag, link id, 48-bit timestamp, SHA-256(key + frame through it)[:6]
    for k, f in enumerate(frames):
        assert f[2] & 0x01 and f[-13] == 7
        assert struct.unpack("<Q", f[-12:-6] + b"\0\0")[0] == ts_of(NOW) + k
        assert f[-6:] == hashlib.sha256(KEY + f[:-6]).digest()[:6]
    # pymavlink's check_signature on the raw frames
    chk = M.MAVLink(None)
    chk.signing.secret_key = KEY
    chk.signing.timestamp = ts_of(NOW)
    assert all(chk.check_signature(bytearray(f), 255, 190) for f in frames)
    # a pymavlink parser configured with the key (and no unsigned callback) decodes them
    rx = M.MAVLink(None)
    rx.signing.secret_key = KEY
    rx.signing.timestamp = ts_of(NOW)
    got = [rx.parse_char(f) for f in frames]
    assert [m.param_value for m in got] == [0.5, 1.5, 2.5]
    assert rx.signing.goodsig_count == 3 and rx.signing.badsig_count == 0
    # ... and refuses them under another key
    bad = M.MAVLink(None)
    bad.signing.secret_key = OTHER
    with pytest.raises(M.MAVError, match="Invalid signature"):
        bad.parse_char(frames[0])


# ----------------------------------------------------------------------------- acceptance rules

def test_wrong_key_is_a_bad_signature_and_moves_nothing():
    v = SigningVerifier(KEY)
    assert v.check(pymav_signed(param_set(), OTHER, ts_of(NOW)), NOW) is Verdict.BAD_SIGNATURE
    assert v.streams == {} and v.newest_ts == 0
    tampered = bytearray(pymav_signed(param_set(), KEY, ts_of(NOW)))
    tampered[-1] ^= 0x01
    assert v.check(bytes(tampered), NOW) is Verdict.BAD_SIGNATURE


def test_the_same_frame_twice_is_replayed():
    v = SigningVerifier(KEY)
    f = pymav_signed(param_set(), KEY, ts_of(NOW))
    assert v.check(f, NOW) is Verdict.ACCEPTED
    assert v.check(f, NOW) is Verdict.REPLAYED
    assert v.check(f, NOW + 3600) is Verdict.REPLAYED
    older = pymav_signed(param_set(), KEY, ts_of(NOW) - 1)
    assert v.check(older, NOW) is Verdict.REPLAYED
    assert v.check(pymav_signed(param_set(), KEY, ts_of(NOW) + 1), NOW) is Verdict.ACCEPTED


def test_a_new_stream_may_be_one_minute_old_and_no_older():
    minute = 60 * 100_000
    now_ts = ts_of(NOW)
    for lag, verdict in ((0, Verdict.ACCEPTED), (59 * 100_000, Verdict.ACCEPTED), (minute, Verdict.ACCEPTED),
                         (minute + 1, Verdict.STALE_STREAM), (3600 * 100_000, Verdict.STALE_STREAM)):
        v = SigningVerifier(KEY)
        assert v.check(pymav_signed(heartbeat(), KEY, now_ts - lag), NOW) is verdict, lag
    # a stale stream stays refused (not recorded), and pymavlink's window is the same minute
    v = SigningVerifier(KEY)
    old = pymav_signed(heartbeat(), KEY, now_ts - minute - 1)
    assert v.check(old, NOW) is Verdict.STALE_STREAM and v.streams == {}
    chk = M.MAVLink(None)
    chk.signing.secret_key = KEY
    chk.signing.timestamp = now_ts
    assert not chk.check_signature(bytearray(old), 255, 190)
    assert chk.check_signature(bytearray(pymav_signed(heartbeat(), KEY, now_ts - minute, compid=191)), 255, 191)


def test_the_window_runs_from_the_newest_accepted_timestamp_too():
    """A vehicle whose clock is behind its peers: the newest accepted frame sets 'now'."""
    v = SigningVerifier(KEY)
    ahead = ts_of(NOW) + 3600 * 100_000
    assert v.check(pymav_signed(heartbeat(), KEY, ahead, compid=1), NOW) is Verdict.ACCEPTED
    assert v.check(pymav_signed(heartbeat(), KEY, ts_of(NOW), compid=2), NOW) is Verdict.STALE_STREAM
    assert v.check(pymav_signed(heartbeat(), KEY, ahead - 100_000, compid=3), NOW) is Verdict.ACCEPTED


def test_a_forged_frame_with_a_huge_timestamp_does_not_block_the_real_stream():
    forged = pymav_signed(param_set(99.0), OTHER, 2**48 - 1)     # the largest timestamp, wrong key
    real = pymav_signed(param_set(1.5), KEY, ts_of(NOW))
    v = SigningVerifier(KEY)
    assert v.check(forged, NOW) is Verdict.BAD_SIGNATURE
    assert v.streams == {} and v.newest_ts == 0
    assert v.check(real, NOW) is Verdict.ACCEPTED
    # a new stream after the forgery is judged against the real clock, not the forged timestamp
    assert v.check(pymav_signed(heartbeat(), KEY, ts_of(NOW), link_id=1), NOW) is Verdict.ACCEPTED
    # pymavlink records the timestamp before it checks the signature: the forgery blocks the stream
    chk = M.MAVLink(None)
    chk.signing.secret_key = KEY
    chk.signing.timestamp = ts_of(NOW)
    assert not chk.check_signature(bytearray(forged), 255, 190)
    assert not chk.check_signature(bytearray(real), 255, 190)


def test_unsigned_frames_are_refused_except_radio_status():
    v = SigningVerifier(KEY)
    for msg in (param_set(), heartbeat(), M.MAVLink_mission_count_message(1, 1, 3, 0),
                M.MAVLink_setup_signing_message(1, 1, list(OTHER), ts_of(NOW))):
        assert v.check(unsigned(msg), NOW) is Verdict.UNSIGNED, msg.get_type()
    assert v.check(unsigned(radio_status()), NOW) is Verdict.UNSIGNED_ALLOWED
    assert Verdict.UNSIGNED_ALLOWED.passes and Verdict.ACCEPTED.passes
    assert not any(x.passes for x in Verdict if x not in (Verdict.ACCEPTED, Verdict.UNSIGNED_ALLOWED))
    # a signed RADIO_STATUS must still carry a good signature
    assert v.check(pymav_signed(radio_status(), OTHER, ts_of(NOW)), NOW) is Verdict.BAD_SIGNATURE
    assert v.streams == {}


def test_garbage_is_malformed():
    v = SigningVerifier(KEY)
    assert v.check(b"", NOW) is Verdict.MALFORMED
    assert v.check(b"\xfe" + bytes(20), NOW) is Verdict.MALFORMED        # MAVLink 1
    f = pymav_signed(param_set(), KEY, ts_of(NOW))
    assert v.check(f[:12 + 13 - 1], NOW) is Verdict.MALFORMED


def test_system_component_and_link_streams_are_independent():
    t = ts_of(NOW)
    v = SigningVerifier(KEY)
    assert v.check(pymav_signed(heartbeat(), KEY, t), NOW) is Verdict.ACCEPTED
    for sysid, compid, link in ((254, 190, 0), (255, 191, 0), (255, 190, 1)):
        # older than (255, 190, 0)'s last, but a stream of its own
        assert v.check(pymav_signed(heartbeat(), KEY, t - 10, sysid, compid, link), NOW) is Verdict.ACCEPTED
    assert v.check(pymav_signed(heartbeat(), KEY, t - 5), NOW) is Verdict.REPLAYED
    assert v.check(pymav_signed(heartbeat(), KEY, t - 5, 255, 190, 1), NOW) is Verdict.ACCEPTED
    assert v.check(pymav_signed(heartbeat(), KEY, t - 5, 255, 190, 1), NOW) is Verdict.REPLAYED
    assert v.streams == {(255, 190, 0): t, (254, 190, 0): t - 10, (255, 191, 0): t - 10, (255, 190, 1): t - 5}


# ----------------------------------------------------------------------------- the outgoing clock

def test_timestamp_units_by_hand():
    assert ts_of(1420070400.0) == 0
    assert ts_of(1420070401.0) == 100_000
    assert ts_of(NOW) == (1_767_225_600 - 1_420_070_400) * 100_000 + 25_000


def test_signing_clock_never_goes_back_and_keeps_up_with_the_wall_clock():
    c = SigningClock()
    walls = [NOW, NOW + 0.5, NOW + 0.5, NOW - 30.0, NOW + 0.50001, NOW + 1.0, NOW - 3600.0]
    out = [c.next(w) for w in walls]
    assert all(b > a for a, b in zip(out, out[1:])), out          # strictly increasing
    for w, ts in zip(walls, out):
        assert ts >= ts_of(w)                                      # never behind the wall clock
    assert out[0] == ts_of(NOW)
    assert out[1] == ts_of(NOW + 0.5) and out[2] == out[1] + 1     # same wall time: one unit on
    assert out[3] == out[2] + 1                                    # the wall clock went back
    assert c.next(NOW, newest_accepted=ts_of(NOW) + 10**9) == ts_of(NOW) + 10**9   # a peer ahead
    assert c.next(NOW) == ts_of(NOW) + 10**9 + 1


def test_pack_signed_timestamps_follow_the_clock_not_pymavlinks_counter():
    tx = M.MAVLink(None, srcSystem=1, srcComponent=1)
    sign_with(tx, KEY, 1)
    clock = SigningClock()
    stamps = []
    for w in (NOW, NOW + 2.0, NOW + 1.0):
        f = pack_signed(heartbeat(), tx, clock, w)
        stamps.append(struct.unpack("<Q", f[-12:-6] + b"\0\0")[0])
    assert stamps == [ts_of(NOW), ts_of(NOW + 2.0), ts_of(NOW + 2.0) + 1]
    sign_with(tx, None, 0)
    f = pack_signed(heartbeat(), tx, clock, NOW)
    assert not f[2] & 0x01 and len(f) == 12 + 9                     # unsigned: no signature block
