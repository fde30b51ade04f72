"""Typed fleet state: what the plants produce, the lockstep codec carries and the controllers read.

Frames (the paper's, docs/controller.md §1.1):
  * world frame ``W``: x, y horizontal, z **up** (gravity is -g e3);
  * body frame ``B``: x forward, y left, z up (FLU), origin at the centre of mass.
Euler angles are Z-Y-X: ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body to world.
Conversion to MAVLink's NED/FRD happens only in ``contracts.lockstep_codec``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

ActuatorMode = Literal["rotor", "channel"]


@dataclass(frozen=True)
class FleetState:
    """State of N vehicles at one instant. Every array has a leading axis of length N.

    time_us:        sim time [us]
    pos_w_m:        (N, 3) position in W [m]
    vel_w_mps:      (N, 3) velocity in W [m/s]
    euler_rad:      (N, 3) roll, pitch, yaw (Z-Y-X) [rad]
    quat_wb:        (N, 4) unit quaternion body->world, scalar first (w, x, y, z)
    omega_b_rps:    (N, 3) body angular rate in B (FLU) [rad/s]
    euler_rate_rps: (N, 3) Euler-angle rates d/dt(roll, pitch, yaw) [rad/s]
    on_ground:      (N,) bool, resting on the ground plane z = 0
    """

    time_us: int
    pos_w_m: np.ndarray
    vel_w_mps: np.ndarray
    euler_rad: np.ndarray
    quat_wb: np.ndarray
    omega_b_rps: np.ndarray
    euler_rate_rps: np.ndarray
    on_ground: np.ndarray

    @property
    def n_vehicles(self) -> int:
        return int(self.pos_w_m.shape[0])

    def vehicle(self, i: int) -> "FleetState":
        """Vehicle i alone: a one-row FleetState (views, not copies)."""
        return FleetState(time_us=self.time_us, pos_w_m=self.pos_w_m[i:i + 1], vel_w_mps=self.vel_w_mps[i:i + 1],
                          euler_rad=self.euler_rad[i:i + 1], quat_wb=self.quat_wb[i:i + 1],
                          omega_b_rps=self.omega_b_rps[i:i + 1], euler_rate_rps=self.euler_rate_rps[i:i + 1],
                          on_ground=np.asarray(self.on_ground)[i:i + 1])
