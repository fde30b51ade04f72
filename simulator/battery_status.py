"""Which exchanges carry BATTERY_STATUS, and what it says (the contract's battery rule,
contracts/LOCKSTEP.md "Battery"), for the lockstep server and the in-process runner alike.

``BatteryStatusFrames.at_exchange(t_k)`` is called once per exchange, after the plant reached
t_k and before the bundle goes out: on tick 0 and on the first exchange at or after each
multiple of 100 ms of sim time it returns every vehicle's payload, laid out by
``contracts.battery_state.encode_battery_status`` from the packs' state at t_k; else None.
``states_at_exchange`` is the same rule seen from the autopilots: each vehicle's latest
decoded ``BatteryState`` (the one the last frame carried), exactly what the lockstep client
keeps (the same bytes, decoded by the same function).
"""
from __future__ import annotations

import numpy as np

from contracts.battery_state import BatteryState, battery_status_due, decode_battery_status, encode_battery_status
from simulator.battery import FleetBattery


class BatteryStatusFrames:
    """The BATTERY_STATUS schedule of one fleet's packs (module docstring)."""

    def __init__(self, battery: FleetBattery) -> None:
        self.battery = battery
        self._previous_us: int | None = None
        self._limited_at_last_frame = np.zeros(battery.n_vehicles, dtype=np.int64)
        self._latest: tuple[BatteryState, ...] | None = None

    def at_exchange(self, time_us: int) -> np.ndarray | None:
        """(N, 54) uint8 payloads when the exchange at ``time_us`` carries BATTERY_STATUS, else None."""
        due = battery_status_due(self._previous_us, time_us)
        self._previous_us = time_us
        if not due:
            return None
        b = self.battery
        limited = b.power_limited_steps
        soc = b.soc
        payloads = encode_battery_status(b.voltage_v, b.current_a, b.consumed_mah, b.energy_j, soc, soc <= 0.0,
                                         limited > self._limited_at_last_frame)
        self._limited_at_last_frame = limited
        return payloads

    def states_at_exchange(self, time_us: int) -> tuple[BatteryState, ...]:
        """Each vehicle's latest BatteryState as its autopilot holds it at ``time_us`` (call
        once per exchange instead of ``at_exchange``)."""
        payloads = self.at_exchange(time_us)
        if payloads is not None:
            self._latest = tuple(decode_battery_status(p.tobytes(), time_us) for p in payloads)
        return self._latest
