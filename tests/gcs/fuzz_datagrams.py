"""Hostile datagrams for a live vehicle's MAVLink ground link (pure, seeded).

Used by tests/gcs/test_fuzz_live.py and bench/fuzz_ground_link.py. Every draw comes from the
``numpy.random.Generator`` passed in (signing timestamps too): a seed gives the same bytes.

Kinds (each a function ``kind(rng, sysid, wrong_key) -> bytes``; ``KINDS`` maps name -> function):
  random_bytes       0..300 random bytes
  foreign_frame      a valid, unsigned MAVLink 2 frame of any common.xml message, random field
                     values (NaN, +-inf, each integer type's extremes, random arrays and strings),
                     addressed to another system when the message has a target_system (neither the
                     vehicle's id nor 0 = broadcast); untargeted messages are drawn from all but the
                     ones the vehicle's protocol machines would act on (MISSION_*, PARAM_*,
                     COMMAND_*: ``harmless_untargeted``). HEARTBEAT stays in (a GCS-type one counts
                     as a ground-station heartbeat when it verifies: harmless), RADIO_STATUS too (the
                     one message a keyed vehicle takes unsigned; it does nothing with it)
  mangled_unsigned   a valid frame addressed TO the vehicle (``sensitive_message``: PARAM_SET,
                     COMMAND_LONG arm/force-disarm 400, MISSION_START 300, DO_SET_MODE 176, NAV_LAND
                     21, MISSION_COUNT, MISSION_CLEAR_ALL, SET_MODE, SETUP_SIGNING), unsigned, then
                     bit-flipped, truncated or given a lying length byte (``mangle``)
  mangled_wrong_key  the same, signed with the wrong key before mangling
  wrong_key          the same messages signed with the wrong key, intact (a bad signature)
  concatenated       2..60 frames of the kinds above back to back in one datagram
  oversized          4 KB..60 KB of frames and garbage in one datagram
The signed kinds need ``wrong_key``; ``datagrams`` leaves them out without one.

``datagrams(rng, sysid, wrong_key)`` yields ``Datagram(kind, data, refused)`` forever;
``refused`` is the number of frames in it that a keyed vehicle must parse and refuse for certain
(1 for an intact unsigned frame other than RADIO_STATUS and for an intact wrong-key frame, else 0):
a lower bound for the growth of its SIG_DROP counter.
"""
from __future__ import annotations

import os
import struct
from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple

import numpy as np

os.environ["MAVLINK20"] = "1"
from contracts.ground.dialect import mavlink2 as M

#: parameters the vehicle holds (hexa-autopilot's table): PARAM_SET targets
PARAM_NAMES = ("POS_XI_BOUND", "COM_DL_LOSS_T", "NAV_DLL_ACT", "GF_ACTION", "GF_MAX_HOR_DIST", "ENV_BREACH_ACT",
               "ATT_C1_R", "POS_C1_X", "POS_DIST_ACC", "TRIG_LAMBDA_Y")

_INT_RANGES = {
    "int8_t": (-2 ** 7, 2 ** 7 - 1), "uint8_t": (0, 2 ** 8 - 1), "int16_t": (-2 ** 15, 2 ** 15 - 1),
    "uint16_t": (0, 2 ** 16 - 1), "int32_t": (-2 ** 31, 2 ** 31 - 1), "uint32_t": (0, 2 ** 32 - 1),
    "int64_t": (-2 ** 63, 2 ** 63 - 1), "uint64_t": (0, 2 ** 64 - 1), "uint8_t_mavlink_version": (0, 255),
}
_F32_MAX = float(np.finfo(np.float32).max)
_F32_TINY = float(np.finfo(np.float32).smallest_subnormal)
_SPECIAL_FLOATS = (float("nan"), float("inf"), float("-inf"), 0.0, -0.0, _F32_MAX, -_F32_MAX, _F32_TINY, 1.0, -1.0)


class Datagram(NamedTuple):
    kind: str
    data: bytes
    refused: int      # frames the keyed vehicle must parse and refuse for certain


def harmless_untargeted(cls) -> bool:
    """An untargeted message the vehicle's machines never act on (only HEARTBEAT's link-loss
    bookkeeping, which is harmless)."""
    return not cls.msgname.startswith(("MISSION_", "PARAM_", "COMMAND_", "SETUP_SIGNING"))


#: every message class of the dialect a foreign frame may be (targeted ones are readdressed)
MESSAGE_CLASSES = tuple(sorted((c for c in M.mavlink_map.values()
                                if "target_system" in c.fieldnames or harmless_untargeted(c)),
                               key=lambda c: c.id))


# ----------------------------------------------------------------------------- field values

def random_int(rng: np.random.Generator, ftype: str) -> int:
    """An integer of ``ftype``: one of its extremes (min, max, 0, 1, -1 or max - 1) 40 % of the
    time, else uniform over the type."""
    lo, hi = _INT_RANGES[ftype]
    if rng.random() < 0.4:
        return (lo, hi, 0, 1, -1 if lo < 0 else hi - 1)[int(rng.integers(5))]
    return int(rng.integers(lo, hi, endpoint=True, dtype=np.uint64 if ftype == "uint64_t" else np.int64))


def random_float(rng: np.random.Generator, ftype: str) -> float:
    r = rng.random()
    if r < 0.4:
        return _SPECIAL_FLOATS[int(rng.integers(len(_SPECIAL_FLOATS)))]
    v = float(rng.normal() * 10.0 ** rng.integers(-6, 30))
    if ftype == "double":
        return v * 10.0 ** int(rng.integers(0, 250)) if rng.random() < 0.1 else v
    return float(np.clip(v, -_F32_MAX, _F32_MAX))


def random_chars(rng: np.random.Generator, n: int) -> bytes:
    """0..n bytes: printable ASCII, or anything (NULs, high bytes) a third of the time."""
    k = int(rng.integers(0, n + 1))
    if rng.random() < 0.33:
        return rng.integers(0, 256, size=k, dtype=np.uint8).tobytes()
    return rng.integers(32, 127, size=k, dtype=np.uint8).tobytes()


def random_value(rng: np.random.Generator, ftype: str, length: int):
    if ftype == "char":
        return random_chars(rng, max(length, 1))
    one = random_float if ftype in ("float", "double") else random_int
    if length:
        return [one(rng, ftype) for _ in range(length)]
    return one(rng, ftype)


def other_system(rng: np.random.Generator, sysid: int) -> int:
    """A system id neither ``sysid`` nor 0 (broadcast, which the vehicle accepts)."""
    s = int(rng.integers(1, 256))
    return s if s != sysid else (s % 255) + 1


def random_message(rng: np.random.Generator, sysid: int, cls=None):
    """A message of a random class (or ``cls``), random field values, never addressed to
    ``sysid`` (nor broadcast) when it has a target_system."""
    cls = cls or MESSAGE_CLASSES[int(rng.integers(len(MESSAGE_CLASSES)))]
    ftypes = dict(zip(cls.fieldnames, cls.fieldtypes))
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    args = []
    for name in cls.fieldnames:
        if name == "target_system":
            args.append(other_system(rng, sysid))
        else:
            args.append(random_value(rng, ftypes[name], lengths[name]))
    return cls(*args)


# ----------------------------------------------------------------------------- packing

def pack(rng: np.random.Generator, msg, key: bytes | None = None, src: tuple[int, int] | None = None) -> bytes:
    """``msg`` as a MAVLink 2 frame from ``src`` (default random) with a random sequence number;
    signed with ``key`` on a random link id and timestamp when given."""
    if src is None:
        src = (int(rng.integers(0, 256)), int(rng.integers(0, 256)))
    mav = M.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    mav.seq = int(rng.integers(0, 256))
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = int(rng.integers(0, 256))
        mav.signing.timestamp = int(rng.integers(1, 2 ** 48))
    return bytes(msg.pack(mav))


def sensitive_message(rng: np.random.Generator, sysid: int, param_names: Sequence[str] = PARAM_NAMES):
    """A message that would change the vehicle if it were accepted, addressed to it (its id or
    broadcast, component 1 or 0)."""
    ts = sysid if rng.random() < 0.8 else 0
    tc = 1 if rng.random() < 0.8 else 0
    nan = float("nan")
    r = int(rng.integers(10))
    if r == 0:
        name = param_names[int(rng.integers(len(param_names)))].encode()
        return M.MAVLink_param_set_message(ts, tc, name, random_float(rng, "float"), M.MAV_PARAM_TYPE_REAL32)
    if r == 1:     # arm, or a forced disarm (param2 = 21196): the one that drops a flying vehicle
        arm = float(rng.integers(0, 2))
        return M.MAVLink_command_long_message(ts, tc, M.MAV_CMD_COMPONENT_ARM_DISARM, int(rng.integers(0, 3)),
                                              arm, 21196.0 if rng.random() < 0.5 else 0.0, nan, nan, nan, nan, nan)
    if r == 2:
        return M.MAVLink_command_long_message(ts, tc, M.MAV_CMD_MISSION_START, 0, 0.0, -1.0, nan, nan, nan, nan, nan)
    if r == 3:     # DO_SET_MODE AUTO.<sub>: LAND 6, RTL 5, LOITER 3, MISSION 4
        sub = float((3, 4, 5, 6)[int(rng.integers(4))])
        return M.MAVLink_command_long_message(ts, tc, M.MAV_CMD_DO_SET_MODE, 0,
                                              float(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), 4.0, sub, nan, nan, nan, nan)
    if r == 4:
        return M.MAVLink_command_long_message(ts, tc, M.MAV_CMD_NAV_LAND, 0, nan, nan, nan, nan, nan, nan, nan)
    if r == 5:
        return M.MAVLink_mission_count_message(ts, tc, int(rng.integers(0, 1200)), int(rng.integers(0, 2)))
    if r == 6:
        return M.MAVLink_mission_clear_all_message(ts, tc, (0, 1, 255)[int(rng.integers(3))])
    if r == 7:
        return M.MAVLink_set_mode_message(ts, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                          (4 << 16) | (int(rng.integers(1, 7)) << 24))
    if r == 8:
        return M.MAVLink_setup_signing_message(ts, tc, rng.integers(0, 256, size=32).tolist(),
                                               int(rng.integers(0, 2 ** 48)))
    return M.MAVLink_command_long_message(ts, tc, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0.0, 21196.0,
                                          nan, nan, nan, nan, nan)


def _gcs_src(rng: np.random.Generator) -> tuple[int, int]:
    """Mostly the real ground station's identity (255, 190), as a spoofer would use."""
    return (255, 190) if rng.random() < 0.7 else (int(rng.integers(0, 256)), int(rng.integers(0, 256)))


# ----------------------------------------------------------------------------- mutations

def bit_flip(rng: np.random.Generator, frame: bytes) -> bytes:
    """1..8 distinct bits flipped (the result always differs)."""
    b = bytearray(frame)
    nbits = len(b) * 8
    for i in rng.choice(nbits, size=min(nbits, int(rng.integers(1, 9))), replace=False):
        b[int(i) // 8] ^= 1 << (int(i) % 8)
    return bytes(b)


def truncate(rng: np.random.Generator, frame: bytes) -> bytes:
    """The first 0..len-1 bytes."""
    return frame[:int(rng.integers(0, len(frame)))]


def lie_length(rng: np.random.Generator, frame: bytes) -> bytes:
    """The payload-length byte replaced by another value."""
    b = bytearray(frame)
    b[1] = (b[1] + int(rng.integers(1, 256))) % 256
    return bytes(b)


MUTATIONS: tuple[Callable[[np.random.Generator, bytes], bytes], ...] = (bit_flip, truncate, lie_length)


def mangle(rng: np.random.Generator, frame: bytes) -> bytes:
    return MUTATIONS[int(rng.integers(len(MUTATIONS)))](rng, frame)


# ----------------------------------------------------------------------------- the kinds

def random_bytes(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None) -> bytes:
    return rng.integers(0, 256, size=int(rng.integers(0, 301)), dtype=np.uint8).tobytes()


def foreign_frame(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None) -> bytes:
    return pack(rng, random_message(rng, sysid))


def mangled_unsigned(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None) -> bytes:
    return mangle(rng, pack(rng, sensitive_message(rng, sysid), src=_gcs_src(rng)))


def mangled_wrong_key(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None) -> bytes:
    assert wrong_key is not None
    return mangle(rng, pack(rng, sensitive_message(rng, sysid), wrong_key, src=_gcs_src(rng)))


def wrong_key(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None) -> bytes:
    assert wrong_key is not None
    return pack(rng, sensitive_message(rng, sysid), wrong_key, src=_gcs_src(rng))


def _frame_of_any_kind(rng: np.random.Generator, sysid: int, key: bytes | None) -> bytes:
    kinds = _SINGLE if key is not None else _SINGLE_UNSIGNED
    return kinds[int(rng.integers(len(kinds)))](rng, sysid, key)


def concatenated(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None) -> bytes:
    return b"".join(_frame_of_any_kind(rng, sysid, wrong_key) for _ in range(int(rng.integers(2, 61))))


def oversized(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None) -> bytes:
    """4097..60000 bytes: a concatenation repeated, random bytes in between, cut to length."""
    n = int(rng.integers(4097, 60001))
    block = concatenated(rng, sysid, wrong_key) + random_bytes(rng, sysid)
    return (block * (n // max(len(block), 1) + 1))[:n]


_SINGLE = (random_bytes, foreign_frame, mangled_unsigned, mangled_wrong_key, wrong_key)
_SINGLE_UNSIGNED = (random_bytes, foreign_frame, mangled_unsigned)

KINDS: dict[str, Callable[[np.random.Generator, int, bytes | None], bytes]] = {
    f.__name__: f for f in (random_bytes, foreign_frame, mangled_unsigned, mangled_wrong_key, wrong_key,
                            concatenated, oversized)}
SIGNED_KINDS = frozenset({"mangled_wrong_key", "wrong_key"})
#: relative frequency of each kind
WEIGHTS = {"random_bytes": 0.18, "foreign_frame": 0.25, "mangled_unsigned": 0.15, "mangled_wrong_key": 0.12,
           "wrong_key": 0.15, "concatenated": 0.13, "oversized": 0.02}

_MSGID = struct.Struct("<I")


def _certainly_refused(kind: str, data: bytes) -> int:
    if kind == "wrong_key":
        return 1
    if kind == "foreign_frame":
        msg_id = _MSGID.unpack(data[7:10] + b"\0")[0]
        return 0 if msg_id == M.MAVLINK_MSG_ID_RADIO_STATUS else 1
    return 0


def datagrams(rng: np.random.Generator, sysid: int, wrong_key: bytes | None = None,
              weights: dict[str, float] | None = None) -> Iterator[Datagram]:
    """Hostile datagrams for vehicle ``sysid``, forever (the kinds drawn by ``weights``)."""
    w = dict(weights or WEIGHTS)
    if wrong_key is None:
        for k in SIGNED_KINDS:
            w.pop(k, None)
    names = [k for k in KINDS if w.get(k, 0.0) > 0.0]
    p = np.array([w[k] for k in names], dtype=float)
    p /= p.sum()
    while True:
        kind = names[int(rng.choice(len(names), p=p))]
        data = KINDS[kind](rng, sysid, wrong_key)
        yield Datagram(kind, data, _certainly_refused(kind, data))
