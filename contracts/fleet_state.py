"""Typed fleet state shared by the plants, the lockstep server and the in-process runner.

Frames (the paper's, controller-spec §1.1):
  * world frame ``W``: x, y horizontal, z **up** (gravity is -g e3);
  * body frame ``B``: x forward, y left, z up (FLU), origin at the centre of mass.
Euler angles are Z-Y-X: ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body to world.
Conversion to MAVLink's NED/FRD happens only in ``contracts.lockstep_codec``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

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


class FleetPlant(Protocol):
    """What the lockstep server and the in-process runner need of a plant.

    ``step`` advances the whole fleet by one fixed step with the actuator values held
    (zero-order hold). Actuator rows are, per vehicle:
      * ``"rotor"`` mode: 6 normalised rotor commands in [0, 1], airframe rotor order;
      * ``"channel"`` mode (paper plant): (u1, u2, u3) [N] position-channel forces of
        eq. (24) in W, then (u_roll, u_pitch, u_yaw) [rad/s^2] attitude-channel inputs of eq. (6).
    """

    actuator_mode: ActuatorMode
    n_vehicles: int
    dt_s: float

    @property
    def time_us(self) -> int: ...

    def step(self, actuators: np.ndarray) -> None: ...

    def true_state(self) -> FleetState: ...


def checked_step_inputs(n_vehicles: int, actuators: np.ndarray, wind_w_mps: np.ndarray | None,
                        calm: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """The (N, 6) actuator rows and (N, 3) wind of one plant step, as float arrays; ``calm``
    stands in for ``None`` wind. A wrong shape or a non-finite value is a ValueError (a plant
    must never integrate garbage); ``what`` names the actuator kind in the message."""
    u = np.asarray(actuators, dtype=float)
    if u.shape != (n_vehicles, 6):
        raise ValueError(f"actuators: expected shape ({n_vehicles}, 6), got {u.shape}")
    if not np.isfinite(u).all():  # the method: a third of np.all's dispatch cost per tick
        raise ValueError(f"actuators: non-finite {what}")
    if wind_w_mps is None:
        return u, calm
    wind = np.asarray(wind_w_mps, dtype=float)
    if wind.shape != (n_vehicles, 3) or not np.isfinite(wind).all():
        raise ValueError(f"wind_w_mps: expected finite shape ({n_vehicles}, 3), got {wind.shape}")
    return u, wind
