"""Euler angles -> quaternion in one compiled loop (numba), for the simulator's per-exchange
noise path (``disturbances.noisy_state_into``): the same formula, operation for operation, as ``contracts.rotation.euler_to_quat``
(tested bit-identical), at ~0.3 µs instead of ~18 µs of numpy calls for a few vehicles."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def euler_to_quat_into(euler_rad: np.ndarray, out: np.ndarray) -> None:
    """(N, 3) roll, pitch, yaw [rad] -> out (N, 4) unit quaternions (w, x, y, z), w >= 0."""
    for i in range(euler_rad.shape[0]):
        cf, sf = np.cos(euler_rad[i, 0] / 2), np.sin(euler_rad[i, 0] / 2)
        ct, st = np.cos(euler_rad[i, 1] / 2), np.sin(euler_rad[i, 1] / 2)
        cp, sp = np.cos(euler_rad[i, 2] / 2), np.sin(euler_rad[i, 2] / 2)
        w = cp * ct * cf + sp * st * sf
        x = cp * ct * sf - sp * st * cf
        y = cp * st * cf + sp * ct * sf
        z = sp * ct * cf - cp * st * sf
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        out[i, 0] = w
        out[i, 1] = x
        out[i, 2] = y
        out[i, 3] = z

