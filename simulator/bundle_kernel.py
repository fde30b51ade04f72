"""The lockstep tick bundles of a whole fleet in one compiled call (numba; byte-level kernel).

Layouts and meaning: ``contracts.lockstep_codec`` (module doc) and contracts/LOCKSTEP.md. This
module only lays bytes out: per vehicle, the frames EXTENDED_SYS_STATE, ATTITUDE, DEBUG_VECT
"EUL_RATE", [DEBUG_FLOAT_ARRAY "BUS_SEQ"], [BATTERY_STATUS], ODOMETRY, each a MAVLink 2 frame (zero-truncated
payload, X.25 CRC with the message's CRC_EXTRA). The codec passes in every constant that comes
from the dialect (message ids, CRC_EXTRA, names, the ODOMETRY tail) so nothing here is typed in
twice.

Why a kernel: the simulator sends N bundles per tick; built frame by frame in Python this
was ~7 us per vehicle on a warm cache and several times that in the lockstep's steady state,
where every process switch leaves the interpreter's caches cold (bench/README.md).
"""
from __future__ import annotations

import numba
import numpy as np

MAGIC_V2 = 0xFD
# frame slots in a bundle, in wire order
SLOT_ESS, SLOT_ATT, SLOT_DVEC, SLOT_DFA, SLOT_BAT, SLOT_ODO = range(6)
FRAME_OVERHEAD = 12  # 10 header + 2 CRC


def _crc_table() -> np.ndarray:
    """CRC-16/MCRF4XX (MAVLink's X.25, reflected polynomial 0x8408) of each byte from 0."""
    table = np.zeros(256, dtype=np.int64)
    for b in range(256):
        crc = b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
        table[b] = crc
    return table


_CRC_TABLE = _crc_table()


@numba.njit(cache=True)
def _put_frame(out, o, msg_id, crc_extra, payload, plen, seq, sysid, compid):
    """One MAVLink 2 frame of payload[:plen] (trailing zeros truncated, >= 1 byte kept) at
    out[o:]; returns the offset after it. The state and the raw feed's bundles both use it."""
    n = plen
    while n > 1 and payload[n - 1] == 0:
        n -= 1
    out[o] = MAGIC_V2
    out[o + 1] = n
    out[o + 2] = 0
    out[o + 3] = 0
    out[o + 4] = seq & 0xFF
    out[o + 5] = sysid
    out[o + 6] = compid
    out[o + 7] = msg_id & 0xFF
    out[o + 8] = (msg_id >> 8) & 0xFF
    out[o + 9] = (msg_id >> 16) & 0xFF
    for k in range(n):
        out[o + 10 + k] = payload[k]
    crc = 0xFFFF
    for k in range(o + 1, o + 10 + n):  # the header after the magic byte, and the payload
        crc = (crc >> 8) ^ _CRC_TABLE[(crc ^ np.int64(out[k])) & 0xFF]
    crc = (crc >> 8) ^ _CRC_TABLE[(crc ^ crc_extra) & 0xFF]
    out[o + 10 + n] = crc & 0xFF
    out[o + 11 + n] = crc >> 8
    return o + FRAME_OVERHEAD + n


@numba.njit(cache=True)
def _put_int(buf, o, value, n_bytes):
    for k in range(n_bytes):
        buf[o + k] = (value >> (8 * k)) & 0xFF


@numba.njit(cache=True)
def _put_floats(buf, o, wire_row_u8, first, count):
    """float32 fields first..first+count-1 of one wire row (as bytes) at buf[o:]."""
    for k in range(4 * count):
        buf[o + k] = wire_row_u8[4 * first + k]


@numba.njit(cache=True)
def encode_bundles(wire_u8, on_ground, landed_codes, time_us, seqs, first_sysid, compid, msg_ids, crc_extras,
                   eul_rate_name, bus_seq_name, relay_u8, battery_u8, odom_tail, out, lens):
    """Bundles of every row of ``wire_u8`` ((N, 76) bytes of the (N, 19) float32 wire values).

    on_ground (N,) 0/1; landed_codes: (MAV_LANDED_STATE_IN_AIR, ..._ON_GROUND); seqs (N,) int64: each vehicle's next frame
    sequence number, advanced in place; relay_u8: 58 float32 as bytes, or empty (no relay frame);
    battery_u8: (N, len) BATTERY_STATUS payloads, or (0, len) (no battery frame);
    out (N, >= max bundle) uint8, lens (N,) int64: bundle i is out[i, :lens[i]]."""
    scratch = np.zeros(256, dtype=np.uint8)
    t_ms = (time_us // 1000) & 0xFFFFFFFF
    for i in range(wire_u8.shape[0]):
        row = wire_u8[i]
        sysid = first_sysid + i
        seq = seqs[i]
        o = 0
        # EXTENDED_SYS_STATE: vtol_state, landed_state
        scratch[0] = 0
        scratch[1] = landed_codes[on_ground[i]]
        o = _put_frame(out[i], o, msg_ids[SLOT_ESS], crc_extras[SLOT_ESS], scratch, 2, seq, sysid, compid)
        seq += 1
        # ATTITUDE: time_boot_ms, roll pitch yaw (wire 13..15), rollspeed pitchspeed yawspeed (wire 10..12)
        _put_int(scratch, 0, t_ms, 4)
        _put_floats(scratch, 4, row, 13, 3)
        _put_floats(scratch, 16, row, 10, 3)
        o = _put_frame(out[i], o, msg_ids[SLOT_ATT], crc_extras[SLOT_ATT], scratch, 28, seq, sysid, compid)
        seq += 1
        # DEBUG_VECT "EUL_RATE": time_usec, x y z (wire 16..18), name[10]
        _put_int(scratch, 0, time_us, 8)
        _put_floats(scratch, 8, row, 16, 3)
        for k in range(10):
            scratch[20 + k] = eul_rate_name[k]
        o = _put_frame(out[i], o, msg_ids[SLOT_DVEC], crc_extras[SLOT_DVEC], scratch, 30, seq, sysid, compid)
        seq += 1
        if relay_u8.shape[0] > 0:
            # DEBUG_FLOAT_ARRAY "BUS_SEQ": time_usec, array_id, name[10], data[58]
            _put_int(scratch, 0, time_us, 8)
            _put_int(scratch, 8, 0, 2)
            for k in range(10):
                scratch[10 + k] = bus_seq_name[k]
            for k in range(relay_u8.shape[0]):
                scratch[20 + k] = relay_u8[k]
            o = _put_frame(out[i], o, msg_ids[SLOT_DFA], crc_extras[SLOT_DFA], scratch,
                           20 + relay_u8.shape[0], seq, sysid, compid)
            seq += 1
        if battery_u8.shape[0] > 0:
            # BATTERY_STATUS: the payload as laid out by contracts.battery_state
            o = _put_frame(out[i], o, msg_ids[SLOT_BAT], crc_extras[SLOT_BAT], battery_u8[i],
                           battery_u8.shape[1], seq, sysid, compid)
            seq += 1
        # ODOMETRY: time_usec, x y z, q[4], vx vy vz, rates (wire 0..12), then the constant tail
        _put_int(scratch, 0, time_us, 8)
        _put_floats(scratch, 8, row, 0, 13)
        for k in range(odom_tail.shape[0]):
            scratch[60 + k] = odom_tail[k]
        o = _put_frame(out[i], o, msg_ids[SLOT_ODO], crc_extras[SLOT_ODO], scratch,
                       60 + odom_tail.shape[0], seq, sysid, compid)
        seq += 1
        seqs[i] = seq & 0xFF
        lens[i] = o
