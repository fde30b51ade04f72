"""contracts/fleet_state.py: one vehicle's row of a fleet state is that row, and a view
(documented: "views, not copies"), so a plant writing the fleet arrays is seen through it."""
from __future__ import annotations

import numpy as np

from contracts.fleet_state import FleetState


def _state(n: int) -> FleetState:
    a = np.arange(n * 3, dtype=float).reshape(n, 3)
    return FleetState(time_us=42, pos_w_m=a.copy(), vel_w_mps=a + 100, euler_rad=a / 100, quat_wb=np.tile(
        [1.0, 0.0, 0.0, 0.0], (n, 1)), omega_b_rps=-a, euler_rate_rps=2 * a, on_ground=np.arange(n) % 2 == 0)


def test_one_vehicle_is_its_row_as_a_view():
    st = _state(4)
    assert st.n_vehicles == 4
    v = st.vehicle(2)
    assert v.n_vehicles == 1 and v.time_us == 42
    for name in ("pos_w_m", "vel_w_mps", "euler_rad", "quat_wb", "omega_b_rps", "euler_rate_rps", "on_ground"):
        assert np.array_equal(getattr(v, name)[0], getattr(st, name)[2]), name
        assert np.shares_memory(getattr(v, name), getattr(st, name)), name
    st.pos_w_m[2] = (7.0, 8.0, 9.0)
    assert v.pos_w_m[0].tolist() == [7.0, 8.0, 9.0]
    assert bool(v.on_ground[0]) is True and bool(st.vehicle(1).on_ground[0]) is False
