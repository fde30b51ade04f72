"""The physics steps of one lockstep exchange of the rigid fleet in one compiled call: per
step the battery draw, the wind sample and the RK4 step, in the order and with the operations
of ``FleetSimulation.step`` (so K steps here are bit for bit K calls of it).

Random draws: the wind's K x N x 3 standard normals come from its generator in one call before
the kernel runs (a Generator's ``standard_normal`` fills an array in draw order, so one
(K, N, 3) call is the same numbers as K calls of (N, 3)). The rotor-speed commands are mapped
once per exchange: the answers are held over it.

Cost: two steps of 4 vehicles ~9 us in one call against ~46 us as two calls of ``step`` (whose
time is mostly the Python around its three kernels); the whole exchange:
bench/bench_sim_exchange.py.
"""
from __future__ import annotations

from typing import Callable

import numba
import numpy as np

from contracts.fleet_state import FleetState
from simulator.battery import FleetBattery, battery_fleet_step
from simulator.disturbances import WindGust
from simulator.rigid_plant import RigidFleetPlant, rk4_fleet_step

_NO_TRACE = (np.zeros((0, 1, 1)), np.zeros((0, 1), dtype=np.bool_), np.zeros((0, 1, 1)), np.zeros((0, 1, 1)))


@numba.njit(cache=True)
def rigid_exchange(state, on_ground, cmd, armed, failure, failed_speed, mix, spin, prm, om_lim, om_floor, dt,
                   wind_mean, gust, gust_a, gust_b, normals,
                   with_battery, bat_prm, bat_grid, bat_st, n_steps,
                   trace_state, trace_ground, trace_gust, trace_bat):
    """``n_steps`` physics steps of the fleet, in place, with the rotor commands ``cmd`` (N, 6)
    held: a disarmed vehicle's are 0, each is clipped to [0, 1] and mapped to Ω_min + c (Ω_max −
    Ω_min) (``RigidFleetPlant.command_speeds_radps``), a failed rotor's (``failure`` != 0) replaced
    by its held speed ``failed_speed`` (``RigidFleetPlant.step``). Per step the packs draw (rotor speeds at
    its start, if ``with_battery``), the gusts advance (g <- a g + b n_k, if ``normals`` has
    rows), the wind mean + g is held over the RK4 step. With trace arrays of n_steps rows,
    row k receives the state, ground flags, gusts and pack states after step k.
    Returns False, having stepped nothing, if a command is not finite."""
    n = state.shape[0]
    lo, hi = om_lim[0], om_lim[1]
    om_cmd = np.empty((n, 6))
    for i in range(n):
        for r in range(6):
            c = cmd[i, r]
            if not np.isfinite(c):
                return False
            if not armed[i]:
                c = 0.0
            elif c < 0.0:
                c = 0.0
            elif c > 1.0:
                c = 1.0
            om_cmd[i, r] = lo + c * (hi - lo) if failure[i, r] == 0 else failed_speed[i, r]
    wind = np.empty((n, 3))
    rotor_speeds = state[:, 13:19]
    for k in range(n_steps):
        if with_battery:
            battery_fleet_step(rotor_speeds, armed, bat_prm, bat_grid, bat_st, dt)
        if normals.shape[0] > 0:
            for i in range(n):
                for c in range(3):
                    gust[i, c] = gust_a * gust[i, c] + gust_b * normals[k, i, c]
        for i in range(n):
            for c in range(3):
                wind[i, c] = wind_mean[i, c] + gust[i, c]
        rk4_fleet_step(state, om_cmd, wind, on_ground, mix, spin, prm, om_lim, om_floor, dt)
        if trace_state.shape[0] > 0:
            trace_state[k] = state
            trace_ground[k] = on_ground
            trace_gust[k] = gust
            if with_battery:
                trace_bat[k] = bat_st
    return True


class RigidExchange:
    """Steps a ``RigidFleetPlant`` with its wind and battery (None: no pack) through whole
    exchanges, on their own arrays (it keeps no state of the fleet)."""

    def __init__(self, plant: RigidFleetPlant, wind: WindGust, battery: FleetBattery | None) -> None:
        self.plant = plant
        self.wind = wind
        self.battery = battery
        self._no_bat = (np.zeros(5), np.zeros((2, 1)), np.zeros((0, 8)))
        self._all_armed = np.ones(plant.n_vehicles, dtype=np.bool_)

    def run(self, actuators: np.ndarray, armed: np.ndarray | None, n_steps: int,
            stop: Callable[[int, FleetState], bool] | None = None) -> int:
        """``n_steps`` steps with the actuators and ``armed`` held (``FleetSimulation.step_exchange``);
        returns the steps taken."""
        p, w, b = self.plant, self.wind, self.battery
        cmd = np.asarray(actuators, dtype=float)
        if cmd.shape != (p.n_vehicles, 6):
            raise ValueError(f"actuators: expected shape ({p.n_vehicles}, 6), got {cmd.shape}")
        armed = self._all_armed if armed is None else np.asarray(armed, dtype=np.bool_)
        normals = w.draw_step_normals(n_steps)
        bat = self._no_bat if b is None else (b.kernel_prm, b.kernel_grid, b.kernel_state)
        if stop is None:
            trace = _NO_TRACE
        else:
            n = p.n_vehicles
            trace = (np.empty((n_steps, n, p.state_array.shape[1])), np.empty((n_steps, n), dtype=np.bool_),
                     np.empty((n_steps, n, 3)), np.empty((n_steps, n, 8)))
        k0 = p.steps_taken
        if not rigid_exchange(p.state_array, p.on_ground_array, cmd, armed, *p.failure_arrays, *p.kernel_arrays, p.dt_s,
                              w.mean_w_mps, w.gust_state, w.decay, w.drive, normals,
                              b is not None, *bat, n_steps, *trace):
            raise ValueError("actuators: non-finite rotor command")
        p.steps_taken = k0 + n_steps
        if stop is None:
            return n_steps
        for j in range(1, n_steps):
            if stop(j, p.state_of(trace[0][j - 1], trace[1][j - 1], (k0 + j) * p.dt_us)):
                # the fleet back to just before step j: the run ends there (the wind's generator
                # stays past the exchange's draws; nothing is drawn after a stop)
                p.state_array[:] = trace[0][j - 1]
                p.on_ground_array[:] = trace[1][j - 1]
                w.gust_state[:] = trace[2][j - 1]
                if b is not None:
                    b.kernel_state[:] = trace[3][j - 1]
                p.steps_taken = k0 + j
                return j
        return n_steps
