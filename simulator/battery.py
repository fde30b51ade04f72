"""The battery packs of a whole fleet, integrated at the physics step (pure core: the pack of
contracts/battery_pack.py driven by the rigid plant's rotor speeds; one compiled call per step).

Model, per vehicle (SI; the rotor model is the plant's, simulator/rigid_plant.py: thrust b Ω²,
drag torque υ Ω² per rotor):
  P_shaft = Σ_r υ Ω_r² |Ω_r|          rotor drag torque times rotor speed, while armed; 0 while
                                       disarmed (the ESCs drive nothing: the plant's idle speed
                                       of a disarmed vehicle is not powered)
  P_motor = P_shaft / η                η = drive_efficiency (ESC and motor losses)
  E       = cells · OCV(soc)           the per-cell curve, linear between its points, held at its
                                       end values outside [0, 1]
  V       = E − R I                    terminal voltage, R = internal_resistance_ohm
  V I     = P_motor + V I_av           the ESCs draw P_motor, the avionics I_av, at the terminals
  => R I² − (E + R I_av) I + (E I_av + P_motor) = 0; the operating point is the smaller root
     (the high-voltage one), written so that it is exact for R = 0 too (I = I_av + P_motor / E):
       I = 2 (E I_av + P_motor) / (E + R I_av + sqrt((E − R I_av)² − 4 R P_motor))
     A negative discriminant means the pack cannot deliver P_motor (its most is
     (E − R I_av)² / 4R, at I = (E + R I_av) / 2R): it delivers that most, the step counts as
     power-limited, nothing is NaN. The battery observes the rotors, it does not slow them: a
     power-limited or empty pack is reported (BATTERY_STATUS faults), the plant flies on.
  soc     = soc_0 − q / C              q: charge drawn since t = 0 [C]; C: capacity [C]
  q̇ = I,   ė = V I                     e: energy delivered at the terminals [J] (what a power
                                       module measures; the pack's own heat R I² comes on top:
                                       E I = V I + R I²)
Below soc 0 the pack goes on at OCV(0) and q goes on counting (the deep discharge is reported).
Left out: the power that spins the rotors up (J_r Ω Ω̇: ~19 J per rotor from rest to hover,
~0.4 s of hover power), the pack's temperature and its slow polarisation (R is one
DC resistance), the ESCs' own idle draw.

Integration: one explicit (left-point) step per physics step, the lockstep's zero-order hold:
the step from t_k to t_k + dt draws I_k, computed from the rotor speeds at t_k, soc(t_k) and
the armed flag held over the step; q_{k+1} = q_k + I_k dt, e_{k+1} = e_k + V_k I_k dt. The
current and voltage reported at t_k are those of the step that ended there (at t = 0: the
avionics alone). ``FleetSimulation.step`` calls ``step`` right before the plant's step, and
``FleetSimulation.step_exchange`` the same kernel at the same point of each physics step
(simulator/fleet_exchange.py), for the lockstep server and the in-process runner alike, so both
integrate the same numbers. Cost: ~0.7 us per physics step for 4 vehicles, ~0.9 us for 16
(bench/bench_battery.py).
"""
from __future__ import annotations

import math
from typing import Sequence

import numba
import numpy as np

from contracts.battery_pack import MAH_TO_C, BatteryOverride, BatteryPack
from contracts.config_error import ConfigError

# columns of the (N, 8) state: capacity [C], soc at t = 0, charge drawn [C], energy delivered
# [J], current and terminal voltage of the last step [A, V], lowest terminal voltage so far [V],
# power-limited steps so far
_CAP, _SOC0, _Q, _E, _I, _V, _VMIN, _LIM = range(8)


@numba.njit(cache=True)
def ocv_cell_v(soc, grid):
    """Open-circuit voltage of one cell [V] at ``soc``: grid = (soc points, volts), linear
    between the points, held at the end values outside them."""
    s = grid[0]
    v = grid[1]
    m = s.shape[0]
    if soc <= s[0]:
        return v[0]
    if soc >= s[m - 1]:
        return v[m - 1]
    k = 1
    while s[k] < soc:
        k += 1
    return v[k - 1] + (v[k] - v[k - 1]) * (soc - s[k - 1]) / (s[k] - s[k - 1])


@numba.njit(cache=True)
def operating_point(e, r, i_av, p_motor):
    """(current [A], power-limited) of a pack of open-circuit voltage ``e`` [V] and resistance
    ``r`` [ohm] feeding ``p_motor`` [W] to the ESCs and ``i_av`` [A] to the avionics (module doc)."""
    b = e + r * i_av
    disc = (e - r * i_av) ** 2 - 4.0 * r * p_motor
    if disc >= 0.0:
        return 2.0 * (e * i_av + p_motor) / (b + math.sqrt(disc)), False
    return b / (2.0 * r), True


@numba.njit(cache=True)
def battery_fleet_step(omega, armed, prm, grid, st, dt):
    """One physics step of every pack, in place. omega (N, n_rotors) rotor speeds at the step's
    start [rad/s]; armed (N,) bool; prm = (υ, 1/η, I_av, R, cells); grid (2, M) the cell curve;
    st (N, 8) the state (columns above)."""
    ups, inv_eta, i_av, r, cells = prm[0], prm[1], prm[2], prm[3], prm[4]
    for i in range(st.shape[0]):
        p_motor = 0.0
        if armed[i]:
            s = 0.0
            for k in range(omega.shape[1]):
                w = abs(omega[i, k])
                s += w * w * w
            p_motor = ups * s * inv_eta
        soc = st[i, 1] - st[i, 2] / st[i, 0]
        e = cells * ocv_cell_v(soc, grid)
        cur, limited = operating_point(e, r, i_av, p_motor)
        v = e - r * cur
        st[i, 2] += cur * dt
        st[i, 3] += v * cur * dt
        st[i, 4] = cur
        st[i, 5] = v
        if v < st[i, 6]:
            st[i, 6] = v
        if limited:
            st[i, 7] += 1.0


class FleetBattery:
    """Every vehicle's pack (module docstring).

    pack: the airframe's; drag_torque_constant_nm_per_radps2: its υ; n_vehicles; dt_s: the
    physics step [s]; overrides: the scenario's per-vehicle capacity and initial charge (one per
    vehicle, or empty: the airframe's pack, full)."""

    def __init__(self, pack: BatteryPack, drag_torque_constant_nm_per_radps2: float, n_vehicles: int,
                 dt_s: float, overrides: Sequence[BatteryOverride] = ()) -> None:
        if overrides and len(overrides) != n_vehicles:
            raise ConfigError(f"vehicles: {len(overrides)} battery entries for {n_vehicles} vehicles")
        self.pack = pack
        self.n_vehicles = n_vehicles
        self.dt_s = float(dt_s)
        self._prm = np.array([drag_torque_constant_nm_per_radps2, 1.0 / pack.drive_efficiency,
                              pack.avionics_current_a, pack.internal_resistance_ohm, float(pack.cells)])
        self._grid = np.ascontiguousarray(np.array(pack.ocv_per_cell_v, dtype=float).T)
        ov = list(overrides) or [BatteryOverride()] * n_vehicles
        self._st = np.zeros((n_vehicles, 8))
        self._st[:, _CAP] = [(o.capacity_mah or pack.capacity_mah) * MAH_TO_C for o in ov]
        self._st[:, _SOC0] = [o.initial_soc for o in ov]
        for i in range(n_vehicles):  # t = 0: the avionics alone
            e = pack.cells * ocv_cell_v(self._st[i, _SOC0], self._grid)
            cur, _ = operating_point(e, pack.internal_resistance_ohm, pack.avionics_current_a, 0.0)
            self._st[i, _I] = cur
            self._st[i, _V] = self._st[i, _VMIN] = e - pack.internal_resistance_ohm * cur
        self._all_armed = np.ones(n_vehicles, dtype=np.bool_)

    def step(self, rotor_speeds_radps: np.ndarray, armed: np.ndarray | None = None) -> None:
        """Draw one physics step: rotor speeds (N, n_rotors) [rad/s] at its start, ``armed`` (N,)
        bool held over it (None = all armed)."""
        if rotor_speeds_radps.shape[0] != self.n_vehicles:
            raise ValueError(f"rotor speeds: expected {self.n_vehicles} rows, got {rotor_speeds_radps.shape}")
        battery_fleet_step(rotor_speeds_radps, self._all_armed if armed is None else armed, self._prm,
                           self._grid, self._st, self.dt_s)

    # the live arrays of ``battery_fleet_step`` (simulator/fleet_exchange.py steps them in place)

    @property
    def kernel_prm(self) -> np.ndarray:
        return self._prm

    @property
    def kernel_grid(self) -> np.ndarray:
        return self._grid

    @property
    def kernel_state(self) -> np.ndarray:
        """(N, 8) the packs' live state (columns above)."""
        return self._st

    # ------------------------------------------------------------------ state (copies)

    @property
    def capacity_mah(self) -> np.ndarray:
        return self._st[:, _CAP] / MAH_TO_C

    @property
    def soc(self) -> np.ndarray:
        """(N,) state of charge [-]: soc_0 − q / C (below 0 once over-drawn)."""
        return self._st[:, _SOC0] - self._st[:, _Q] / self._st[:, _CAP]

    @property
    def consumed_mah(self) -> np.ndarray:
        """(N,) charge drawn since t = 0 [mAh]."""
        return self._st[:, _Q] / MAH_TO_C

    @property
    def energy_j(self) -> np.ndarray:
        """(N,) energy delivered at the terminals since t = 0 [J]."""
        return self._st[:, _E].copy()

    @property
    def current_a(self) -> np.ndarray:
        """(N,) current of the last step [A] (t = 0: the avionics')."""
        return self._st[:, _I].copy()

    @property
    def voltage_v(self) -> np.ndarray:
        """(N,) terminal voltage of the last step [V]."""
        return self._st[:, _V].copy()

    @property
    def min_voltage_v(self) -> np.ndarray:
        """(N,) lowest terminal voltage of any step so far (t = 0 included) [V]."""
        return self._st[:, _VMIN].copy()

    @property
    def power_limited_steps(self) -> np.ndarray:
        """(N,) int: steps in which the pack could not deliver what the motors drew."""
        return self._st[:, _LIM].astype(np.int64)
