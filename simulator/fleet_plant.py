"""What the lockstep server and the in-process runner need of a fleet plant, and the one
check of a plant step's inputs both plants share (the state type: ``contracts.fleet_state``)."""
from __future__ import annotations

from typing import Protocol

import numpy as np

from contracts.fleet_state import ActuatorMode, FleetState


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
