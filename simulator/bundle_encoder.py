"""Tick bundles for the simulator side of the lockstep: the whole fleet's in one compiled call.

``BundleEncoder`` lays out every vehicle's tick bundle (layouts: ``contracts.lockstep_codec``,
contracts/LOCKSTEP.md) with ``simulator.bundle_kernel``; ``tick_bundle`` is one vehicle of it.
Kept apart from the codec because it needs numba, which the autopilot process must not import
(its memory budget; the autopilot only decodes bundles).
"""
from __future__ import annotations

import numpy as np

from contracts.battery_state import BATTERY_STATUS_LEN, MSG_BATTERY_STATUS
from contracts.fleet_state import FleetState
from contracts.lockstep_codec import (BUNDLE_PAYLOAD_LEN, BUS_RELAY_MAX_VEHICLES, BUS_SEQ_NAME_RAW,
                                      EULER_RATE_NAME_RAW, MAV_LANDED_STATE_IN_AIR, MAV_LANDED_STATE_ON_GROUND,
                                      MSG_ATTITUDE, MSG_DEBUG_FLOAT_ARRAY, MSG_DEBUG_VECT, MSG_EXTENDED_SYS_STATE,
                                      MSG_ODOMETRY, ODOMETRY_TAIL, SIM_COMPID)
from contracts.mavlink_frame import CRC_EXTRA
from simulator.bundle_kernel import FRAME_OVERHEAD, encode_bundles

# Constants of the bundle kernel, all from the layouts above and pymavlink's dialect.
_BUNDLE_MSG_IDS = np.array([MSG_EXTENDED_SYS_STATE, MSG_ATTITUDE, MSG_DEBUG_VECT, MSG_DEBUG_FLOAT_ARRAY,
                            MSG_BATTERY_STATUS, MSG_ODOMETRY], dtype=np.int64)
_BUNDLE_CRC_EXTRAS = np.array([CRC_EXTRA[m] for m in _BUNDLE_MSG_IDS], dtype=np.int64)
_EUL_RATE_U8 = np.frombuffer(EULER_RATE_NAME_RAW, dtype=np.uint8)
_BUS_SEQ_U8 = np.frombuffer(BUS_SEQ_NAME_RAW, dtype=np.uint8)
_ODOM_TAIL_U8 = np.frombuffer(ODOMETRY_TAIL, dtype=np.uint8)
_NO_RELAY = np.zeros(0, dtype=np.uint8)
_NO_BATTERY = np.zeros((0, BATTERY_STATUS_LEN), dtype=np.uint8)
_LANDED_CODES = np.array([MAV_LANDED_STATE_IN_AIR, MAV_LANDED_STATE_ON_GROUND], dtype=np.uint8)
BUNDLE_MAX_LEN = len(BUNDLE_PAYLOAD_LEN) * FRAME_OVERHEAD + sum(BUNDLE_PAYLOAD_LEN.values())


class BundleEncoder:
    """Every vehicle's tick bundle in one compiled call (``simulator.bundle_kernel``), with the
    per-vehicle frame sequence numbers it advances. ``encode`` returns (out, lens): bundle i is
    ``out[i, :lens[i]]`` (the array is reused by the next call)."""

    def __init__(self, n_vehicles: int, first_sysid: int = 1) -> None:
        self.seqs = np.zeros(n_vehicles, dtype=np.int64)
        self.first_sysid = first_sysid
        self._out = np.zeros((n_vehicles, BUNDLE_MAX_LEN), dtype=np.uint8)
        self._lens = np.zeros(n_vehicles, dtype=np.int64)
        self._relay = np.zeros(BUS_RELAY_MAX_VEHICLES, dtype="<f4")

    def encode(self, state: FleetState, wire: np.ndarray, relay: list[int] | None = None,
               battery: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``wire``: ``ned_wire_values`` rows of these vehicles; ``relay``: the fleet's bus
        sequence numbers of the previous tick (None: no bus in use); ``battery``: (N, 54) uint8
        BATTERY_STATUS payloads of these vehicles (``contracts.battery_state``), None: no frame."""
        if relay is None:
            relay_u8 = _NO_RELAY
        else:
            if len(relay) > BUS_RELAY_MAX_VEHICLES:
                raise ValueError(f"the bus relay carries at most {BUS_RELAY_MAX_VEHICLES} vehicles")
            self._relay[:len(relay)] = relay
            self._relay[len(relay):] = 0.0
            relay_u8 = self._relay.view(np.uint8)
        on_ground = np.ascontiguousarray(state.on_ground, dtype=bool).view(np.uint8)
        encode_bundles(np.ascontiguousarray(wire, dtype="<f4").view(np.uint8), on_ground, _LANDED_CODES,
                       int(state.time_us),
                       self.seqs, self.first_sysid, SIM_COMPID, _BUNDLE_MSG_IDS, _BUNDLE_CRC_EXTRAS,
                       _EUL_RATE_U8, _BUS_SEQ_U8, relay_u8, _NO_BATTERY if battery is None else battery,
                       _ODOM_TAIL_U8, self._out, self._lens)
        return self._out, self._lens


def tick_bundle(state: FleetState, wire: np.ndarray, i: int, seq: int, relay: list[int] | None = None,
                battery: np.ndarray | None = None) -> tuple[bytes, int]:
    """The tick bundle of vehicle i (sysid i+1) from ``ned_wire_values``; returns (bytes, next seq).
    ``relay``: the fleet's bus sequence numbers of the previous tick (None: no bus in use);
    ``battery``: the fleet's (N, 54) BATTERY_STATUS payloads (None: no frame).
    (One vehicle of ``BundleEncoder``: the same kernel.)"""
    enc = BundleEncoder(1, first_sysid=i + 1)
    enc.seqs[0] = seq & 0xFF
    out, lens = enc.encode(state.vehicle(i), wire[i:i + 1], relay, None if battery is None else battery[i:i + 1])
    return out[0, :lens[0]].tobytes(), int(enc.seqs[0])


