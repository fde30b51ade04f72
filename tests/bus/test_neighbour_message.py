"""Neighbour-message codec: exact round trips, the documented byte layout written out by hand,
and every malformed payload rejected with a reason."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from autopilot.control.vehicle_controller import NeighbourState
from autopilot.bus.neighbour_message import SIZE_BYTES, NeighbourMessageError, decode, encode


def hand_layout(sysid: int, seq: int, time_us: int, values: list[float], magic: bytes = b"HXNS",
                version: int = 1) -> bytes:
    """The module docstring's table, field by field, without the codec's Struct."""
    out = magic + version.to_bytes(2, "little") + sysid.to_bytes(2, "little")
    out += seq.to_bytes(8, "little") + time_us.to_bytes(8, "little")
    for v in values:
        out += struct.pack("<d", v)
    return out


def test_size_is_72_bytes_and_matches_hand_layout():
    st = NeighbourState(3, 17, 1_234_567, (0.1, -0.2, 3e-9), (0.5, -1.5, math.pi))
    raw = encode(st)
    assert SIZE_BYTES == 72 and len(raw) == 72
    assert raw == hand_layout(3, 17, 1_234_567, [0.1, -0.2, 3e-9, 0.5, -1.5, math.pi])
    # spot-check offsets of the table: seq at 8, first angle at 48
    assert int.from_bytes(raw[8:16], "little") == 17
    assert struct.unpack("<d", raw[48:56])[0] == 0.5


def test_round_trip_is_bit_exact_over_random_and_extreme_values():
    rng = np.random.default_rng(7)
    specials = [0.0, -0.0, 5e-324, -1.7976931348623157e308, 1e-300, 2.0**-1074, 1.0 + 2.0**-52]
    for k in range(500):
        vals = rng.normal(scale=10.0 ** rng.integers(-12, 6), size=6).tolist()
        if k < len(specials):
            vals[k % 6] = specials[k]
        st = NeighbourState(int(rng.integers(1, 256)), int(rng.integers(1, 2**63)),
                            int(rng.integers(0, 2**63)), tuple(vals[:3]), tuple(vals[3:]))
        back = decode(encode(st))
        assert back == st
        # bit-exact, including the sign of zero
        assert [struct.pack("<d", v) for v in (*back.error_rad, *back.angle_rad)] == \
               [struct.pack("<d", v) for v in vals]
    assert decode(encode(NeighbourState(255, 2**64 - 1, 2**64 - 1, (0, 0, 0), (0, 0, 0)))).seq == 2**64 - 1


def test_numpy_scalars_encode_as_plain_values():
    st = NeighbourState(np.int64(2), np.int64(5), np.int64(1000), tuple(np.array([0.25, 0.5, 0.75])),
                        (np.float64(1.0), np.float64(2.0), np.float64(3.0)))
    back = decode(encode(st))
    assert back == NeighbourState(2, 5, 1000, (0.25, 0.5, 0.75), (1.0, 2.0, 3.0))
    assert type(back.error_rad[0]) is float and type(back.seq) is int


GOOD = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]


@pytest.mark.parametrize("raw, reason", [
    (b"", "0 bytes, expected 72"),
    (hand_layout(1, 1, 0, GOOD)[:-1], "71 bytes"),
    (hand_layout(1, 1, 0, GOOD) + b"\0", "73 bytes"),
    (hand_layout(1, 1, 0, GOOD, magic=b"HXNT"), "bad magic"),
    (hand_layout(1, 1, 0, GOOD, version=2), "unsupported version 2"),
    (hand_layout(0, 1, 0, GOOD), "sysid 0 outside"),
    (hand_layout(256, 1, 0, GOOD), "sysid 256 outside"),
    (hand_layout(4, 0, 0, GOOD), "seq 0 outside"),
    (hand_layout(4, 9, 0, [0.1, math.nan, 0.3, 0.4, 0.5, 0.6]), "error_rad[1] is not finite"),
    (hand_layout(4, 9, 0, [0.1, 0.2, 0.3, 0.4, 0.5, -math.inf]), "angle_rad[2] is not finite"),
])
def test_malformed_payloads_are_rejected_with_reason(raw, reason):
    with pytest.raises(NeighbourMessageError, match=reason.replace("[", r"\[").replace("]", r"\]")):
        decode(raw)


@pytest.mark.parametrize("st, reason", [
    (NeighbourState(1, 1, 0, (math.inf, 0.0, 0.0), (0.0, 0.0, 0.0)), "error_rad\\[0\\] is not finite"),
    (NeighbourState(1, 0, 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "seq 0"),
    (NeighbourState(300, 1, 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "sysid 300"),
    (NeighbourState(1, 1, -5, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "time_us -5"),
    (NeighbourState(1, 1, 0, (0.0, 0.0), (0.0, 0.0, 0.0)), "3 values each"),
])
def test_encoder_refuses_what_the_decoder_would_reject(st, reason):
    with pytest.raises(NeighbourMessageError, match=reason):
        encode(st)
