"""The battery state an autopilot gets over the lockstep: BATTERY_STATUS (147, common.xml) in
the tick bundle, and the typed value it decodes to (contract: contracts/LOCKSTEP.md "Battery").

Schedule: a vehicle whose plant has a battery gets one BATTERY_STATUS in the bundle of tick 0
and of the first exchange at or after every multiple of ``BATTERY_STATUS_PERIOD_US`` of sim
time (``battery_status_due``); the connect-time announcement says so (``BAT_PER_US``, 0 = no
battery). The frame holds the pack's state at the bundle's t_k.

Fields (units of common.xml; every value rounded to the nearest unit, ties to even, and
clipped to its field's range):
  voltages[0]        pack terminal voltage [mV]; voltages[1..9] UINT16_MAX (not used)
  current_battery    pack current [cA]
  current_consumed   charge drawn since the run started [mAh]
  energy_consumed    energy delivered at the terminals since the run started [hJ]
  battery_remaining  state of charge [%], 0..100
  id 0, battery_function MAV_BATTERY_FUNCTION_ALL, type MAV_BATTERY_TYPE_LIPO,
  temperature INT16_MAX (unknown)
  extensions: time_remaining 0 (not provided), charge_state 0 (UNDEFINED: thresholds are the
  autopilot's), voltages_ext 0 (not used), mode 0 (UNKNOWN), fault_bitmask:
  MAV_BATTERY_FAULT_DEEP_DISCHARGE while the state of charge is <= 0,
  MAV_BATTERY_FAULT_OVER_CURRENT when the pack could not deliver the power the motors asked
  for in a physics step since the previous BATTERY_STATUS.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

MSG_BATTERY_STATUS = 147
BATTERY_STATUS_PERIOD_US = 100_000  # sim time between two BATTERY_STATUS frames [us]

MAV_BATTERY_FUNCTION_ALL = 1
MAV_BATTERY_TYPE_LIPO = 1
MAV_BATTERY_FAULT_DEEP_DISCHARGE = 1
MAV_BATTERY_FAULT_OVER_CURRENT = 8
INT16_MAX = 32767
UINT16_MAX = 65535

#: the payload in MAVLink 2 wire order (fields sorted by type size, then the extensions)
BATTERY_STATUS_DTYPE = np.dtype([
    ("current_consumed", "<i4"), ("energy_consumed", "<i4"), ("temperature", "<i2"), ("voltages", "<u2", (10,)),
    ("current_battery", "<i2"), ("id", "u1"), ("battery_function", "u1"), ("type", "u1"),
    ("battery_remaining", "i1"),
    ("time_remaining", "<i4"), ("charge_state", "u1"), ("voltages_ext", "<u2", (4,)), ("mode", "u1"),
    ("fault_bitmask", "<u4")])
_STRUCT = struct.Struct("<iih10HhBBBbiB4HBI")
BATTERY_STATUS_LEN = _STRUCT.size  # 54
assert BATTERY_STATUS_DTYPE.itemsize == BATTERY_STATUS_LEN


@dataclass(frozen=True)
class BatteryState:
    """One vehicle's pack as its autopilot sees it (the decoded BATTERY_STATUS).

    time_us:           tick stamp of the bundle that carried it [us] (the state is of that time)
    voltage_v:         terminal voltage [V] (mV on the wire)
    current_a:         current drawn from the pack [A] (cA)
    consumed_mah:      charge drawn since the run started [mAh] (whole mAh)
    energy_consumed_j: energy delivered since the run started [J] (whole hJ)
    remaining_frac:    state of charge [0..1] (whole percent)
    deep_discharge:    the pack is empty (state of charge <= 0)
    power_limited:     since the previous frame the pack could not deliver what the motors drew
    Unknown fields on the wire (-1, UINT16_MAX) decode to NaN."""

    time_us: int
    voltage_v: float
    current_a: float
    consumed_mah: float
    energy_consumed_j: float
    remaining_frac: float
    deep_discharge: bool
    power_limited: bool

    @property
    def healthy(self) -> bool:
        """No fault flagged (neither empty nor power-limited)."""
        return not (self.deep_discharge or self.power_limited)


def battery_status_due(previous_us: int | None, time_us: int) -> bool:
    """Does the exchange at ``time_us`` carry BATTERY_STATUS? ``previous_us``: the exchange
    before it (None at tick 0). True at tick 0 and at the first exchange at or after each
    multiple of the period: t_{k-1} < m P <= t_k."""
    return previous_us is None or time_us // BATTERY_STATUS_PERIOD_US != previous_us // BATTERY_STATUS_PERIOD_US


def encode_battery_status(voltage_v: np.ndarray, current_a: np.ndarray, consumed_mah: np.ndarray,
                          energy_j: np.ndarray, remaining_frac: np.ndarray, deep_discharge: np.ndarray,
                          power_limited: np.ndarray) -> np.ndarray:
    """(N, 54) uint8: every vehicle's BATTERY_STATUS payload (module docstring), from (N,) arrays."""
    n = len(voltage_v)
    p = np.zeros(n, dtype=BATTERY_STATUS_DTYPE)
    p["current_consumed"] = np.clip(np.rint(consumed_mah), 0, 2 ** 31 - 1)
    p["energy_consumed"] = np.clip(np.rint(np.asarray(energy_j) / 100.0), 0, 2 ** 31 - 1)
    p["temperature"] = INT16_MAX
    p["voltages"] = UINT16_MAX
    p["voltages"][:, 0] = np.clip(np.rint(np.asarray(voltage_v) * 1000.0), 0, UINT16_MAX - 1)
    p["current_battery"] = np.clip(np.rint(np.asarray(current_a) * 100.0), 0, INT16_MAX)
    p["battery_function"] = MAV_BATTERY_FUNCTION_ALL
    p["type"] = MAV_BATTERY_TYPE_LIPO
    p["battery_remaining"] = np.clip(np.rint(np.asarray(remaining_frac) * 100.0), 0, 100)
    p["fault_bitmask"] = (np.where(deep_discharge, MAV_BATTERY_FAULT_DEEP_DISCHARGE, 0)
                          | np.where(power_limited, MAV_BATTERY_FAULT_OVER_CURRENT, 0))
    return p.view(np.uint8).reshape(n, BATTERY_STATUS_LEN)


def decode_battery_status(payload: bytes, time_us: int) -> BatteryState:
    """The BatteryState of a BATTERY_STATUS payload (zero-truncated or full) carried at ``time_us``."""
    if len(payload) < BATTERY_STATUS_LEN:
        payload = bytes(payload) + bytes(BATTERY_STATUS_LEN - len(payload))
    (consumed, energy, _temp, mv, *_cells, ca, _id, _fn, _type, remaining, _t_rem, _charge,
     _e0, _e1, _e2, _e3, _mode, faults) = _STRUCT.unpack_from(payload)
    nan = float("nan")
    return BatteryState(time_us=time_us,
                        voltage_v=mv / 1000.0 if mv != UINT16_MAX else nan,
                        current_a=ca / 100.0 if ca != -1 else nan,
                        consumed_mah=float(consumed) if consumed != -1 else nan,
                        energy_consumed_j=energy * 100.0 if energy != -1 else nan,
                        remaining_frac=remaining / 100.0 if remaining != -1 else nan,
                        deep_discharge=bool(faults & MAV_BATTERY_FAULT_DEEP_DISCHARGE),
                        power_limited=bool(faults & MAV_BATTERY_FAULT_OVER_CURRENT))
