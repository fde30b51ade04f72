"""Per-tick record of a fleet run, preallocated so that recording costs a few array copies per tick.

Everything is sampled once per physics tick k at t_k, before the plant integrates to t_{k+1}.
Positions and attitudes are the plant's *true* state (what the envelope constrains), not the
noisy measurement the controllers saw.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class RunHistory:
    """Arrays of shape (T, N, ...) for T ticks and N vehicles.

    t_s:            (T,) mission time [s]
    pos_w_m:        (T, N, 3) true position in W [m]
    ref_w_m:        (T, N, 3) the vehicle's own reference y_d + offset [m]
    euler_rad:      (T, N, 3) true roll, pitch, yaw [rad]
    att_ref_rad:    (T, N, 3) the vehicle's attitude reference y_{i,0} from eq. (25) [rad]
    held_cmd:       (T, N, 3) held attitude-channel commands theta_{i,q} [rad/s^2]
    events:         (T, N, 3) bool, an actuator event fired at this sample
    actuators:      (T, N, 6) what was sent to the plant (channel or rotor mode)
    barrier:        (T, N, 3) bool, the controller's barrier guard was active
    battery:        per exchange (not per tick), each vehicle's latest ``BatteryState`` as its
                    autopilot holds it (contracts/LOCKSTEP.md "Battery"); None: no battery
                    (or a history not from the in-process runner)
    """

    t_s: np.ndarray
    pos_w_m: np.ndarray
    ref_w_m: np.ndarray
    euler_rad: np.ndarray
    att_ref_rad: np.ndarray
    held_cmd: np.ndarray
    events: np.ndarray
    actuators: np.ndarray
    barrier: np.ndarray
    n_ticks: int = 0
    battery: list | None = None

    @classmethod
    def allocate(cls, n_ticks: int, n_vehicles: int) -> "RunHistory":
        T, N = n_ticks, n_vehicles
        return cls(t_s=np.zeros(T), pos_w_m=np.zeros((T, N, 3)), ref_w_m=np.zeros((T, N, 3)),
                   euler_rad=np.zeros((T, N, 3)), att_ref_rad=np.zeros((T, N, 3)),
                   held_cmd=np.zeros((T, N, 3)), events=np.zeros((T, N, 3), dtype=bool),
                   actuators=np.zeros((T, N, 6)), barrier=np.zeros((T, N, 3), dtype=bool))

    def trimmed(self) -> "RunHistory":
        """The recorded prefix (a run that stopped early, e.g. on divergence)."""
        k = self.n_ticks
        return RunHistory(self.t_s[:k], self.pos_w_m[:k], self.ref_w_m[:k], self.euler_rad[:k],
                          self.att_ref_rad[:k], self.held_cmd[:k], self.events[:k],
                          self.actuators[:k], self.barrier[:k], k, self.battery)
