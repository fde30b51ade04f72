"""Airframes as tables (ArduPilot ``SIM_Frame`` style): mass, inertia and a rotor list.

Everything the plants and the mixer need is derived from the rotor table, never from
branches on a frame name. Frames: body B is FLU (x forward, y left, z up),
docs/controller.md §1.1. Rotor r sits at ``(L cos β_r, L sin β_r, 0)`` in B.

Sign conventions (docs/controller.md §10.1):
  * thrust of rotor r: ``F_r = b Ω_r²`` along +z_B;
  * roll torque  ``U2 = Σ y_r F_r``, pitch torque ``U3 = −Σ x_r F_r``;
  * yaw torque   ``U4 = Σ spin_r υ Ω_r²`` with ``spin = +1`` for a rotor turning clockwise
    seen from above (its reaction torque on the body is +z, i.e. +yaw);
  * net rotor angular momentum along +z_B ``Ω̄ = −Σ spin_r Ω_r`` (= Σeven − Σodd for the
    paper's numbering), used by the gyroscopic torque ``G_a`` of eq. (1).

YAML schema (units in key names; see ``contracts/airframes/*.yaml``)::

    name: hexa_2kg
    mass_kg: 2.0
    inertia_kgm2: [Jx, Jy, Jz]                 # principal axes = body axes
    rotors: [{azimuth_deg: 30, arm_m: 0.275, spin: 1}, ...]
    lift_constant_n_per_radps2: b
    drag_torque_constant_nm_per_radps2: υ
    rotor_inertia_kgm2: J_r
    rotor_speed_min_radps: ..., rotor_speed_max_radps: ...
    motor_time_constant_s: τ                   # 0 = no lag
    drag_coeff_nspm: [k1, k2, k3]              # translational drag K (eq. 1), W axes
    damping_torque_coeff_nmsprad: [dφ, dθ, dψ] # D = diag(d)·Θ̇ (eq. 1)
    channel_input_limit_radps2: u_N            # eq. (6) saturation, angular-acceleration units
    gravity_mps2: 9.81                         # optional, default 9.81
    battery: {cells: 4, capacity_mah: 5000, ...}   # optional: the pack (contracts/battery_pack.py);
                                               # without it the vehicle has no battery

The paper airframe has none: the paper plant takes channel forces, not rotor speeds, so there
is no rotor power to draw (its vehicles report "no battery").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from contracts.battery_pack import BatteryPack, parse_battery_pack
from contracts.config_error import ConfigError
from contracts.config_values import check_keys, load_yaml_mapping
from contracts.suggest import did_you_mean
from contracts.config_values import number as _num
from contracts.config_values import vec3 as _vec3

AIRFRAME_DIR = Path(__file__).resolve().parent / "airframes"


@dataclass(frozen=True)
class Rotor:
    """One rotor of the table.

    azimuth_deg: angle of the arm from +x_B towards +y_B [deg]
    arm_m:       distance from the centre of mass in the x-y plane of B [m]
    spin:        +1 clockwise seen from above (+yaw reaction torque), −1 counter-clockwise
    """

    azimuth_deg: float
    arm_m: float
    spin: int


@dataclass(frozen=True)
class Airframe:
    """Physical parameters of one vehicle type (all SI, units in the names)."""

    name: str
    mass_kg: float
    inertia_kgm2: tuple[float, float, float]
    rotors: tuple[Rotor, ...]
    lift_constant_n_per_radps2: float
    drag_torque_constant_nm_per_radps2: float
    rotor_inertia_kgm2: float
    rotor_speed_min_radps: float
    rotor_speed_max_radps: float
    motor_time_constant_s: float
    drag_coeff_nspm: tuple[float, float, float]
    damping_torque_coeff_nmsprad: tuple[float, float, float]
    channel_input_limit_radps2: float
    gravity_mps2: float = 9.81
    battery: BatteryPack | None = None  # None: the vehicle has no battery

    @property
    def n_rotors(self) -> int:
        return len(self.rotors)

    def rotor_positions_b_m(self) -> np.ndarray:
        """(n_rotors, 2) rotor hub positions (x, y) in B [m]."""
        beta = np.radians([r.azimuth_deg for r in self.rotors])
        arm = np.array([r.arm_m for r in self.rotors])
        return np.stack([arm * np.cos(beta), arm * np.sin(beta)], axis=1)

    def spins(self) -> np.ndarray:
        """(n_rotors,) spin signs (+1 clockwise seen from above)."""
        return np.array([float(r.spin) for r in self.rotors])

    def spin_layout(self) -> str:
        """The spin directions in rotor order as letters, ``P`` for +1 (clockwise seen from above)
        and ``N`` for −1: ``"PNPNPN"`` for the paper's hexa (the notation of Du et al. 2015)."""
        return "".join("P" if r.spin > 0 else "N" for r in self.rotors)

    def mixing_matrix(self) -> np.ndarray:
        """(4, n_rotors) map from squared rotor speeds w = Ω² [rad²/s²] to the wrench
        U = (U1 [N], U2, U3, U4 [N·m]) of docs/controller.md §10.1, built from the rotor table."""
        b = self.lift_constant_n_per_radps2
        ups = self.drag_torque_constant_nm_per_radps2
        xy = self.rotor_positions_b_m()
        return np.stack([
            np.full(self.n_rotors, b),     # U1 = Σ b w_r
            b * xy[:, 1],                  # U2 = Σ y_r b w_r        (roll)
            -b * xy[:, 0],                 # U3 = −Σ x_r b w_r       (pitch)
            ups * self.spins(),            # U4 = Σ spin_r υ w_r     (yaw)
        ])

    def mixing_pinv(self) -> np.ndarray:
        """(n_rotors, 4) minimum-norm right inverse of ``mixing_matrix`` (docs/controller.md §10.2)."""
        return np.linalg.pinv(self.mixing_matrix())

    def max_thrust_n(self) -> float:
        """Collective thrust with every rotor at ``rotor_speed_max_radps`` [N]."""
        return self.n_rotors * self.lift_constant_n_per_radps2 * self.rotor_speed_max_radps ** 2

    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_mps2

    def hover_thrust_fraction(self) -> float:
        """Weight / max thrust [-]; about 0.5 for a well-sized multirotor."""
        return self.weight_n() / self.max_thrust_n()

    def hover_rotor_speed_radps(self) -> float:
        """Equal rotor speed whose thrust balances the weight [rad/s]."""
        return math.sqrt(self.weight_n() / (self.n_rotors * self.lift_constant_n_per_radps2))

    def hover_command(self) -> float:
        """Normalised rotor command c ∈ [0, 1] giving the hover speed (rigid plant's map
        Ω_cmd = Ω_min + c (Ω_max − Ω_min))."""
        lo, hi = self.rotor_speed_min_radps, self.rotor_speed_max_radps
        return (self.hover_rotor_speed_radps() - lo) / (hi - lo)


_KEYS = {"name", "mass_kg", "inertia_kgm2", "rotors", "lift_constant_n_per_radps2",
         "drag_torque_constant_nm_per_radps2", "rotor_inertia_kgm2", "rotor_speed_min_radps",
         "rotor_speed_max_radps", "motor_time_constant_s", "drag_coeff_nspm",
         "damping_torque_coeff_nmsprad", "channel_input_limit_radps2", "gravity_mps2", "battery"}
_REQUIRED = _KEYS - {"gravity_mps2", "name", "battery"}
_ROTOR_KEYS = {"azimuth_deg", "arm_m", "spin"}


def parse_airframe(data: dict, where: str = "<airframe>") -> Airframe:
    """Validate a parsed airframe mapping; every error names ``where``, the key and why."""
    check_keys(where, data, _KEYS)
    missing = sorted(_REQUIRED - set(data))
    if missing:
        raise ConfigError(f"{where}: missing key '{missing[0]}'")

    inertia = _vec3(f"{where}: inertia_kgm2", data["inertia_kgm2"], positive=True)
    jx, jy, jz = inertia
    # Principal moments of a physical body obey the triangle inequalities (J_i ≤ J_j + J_k).
    for a, b_, c, lbl in ((jx, jy, jz, "Jx"), (jy, jz, jx, "Jy"), (jz, jx, jy, "Jz")):
        if a > b_ + c:
            raise ConfigError(f"{where}: inertia_kgm2: {lbl} = {a} exceeds the sum of the other two "
                              "(not the inertia of a physical body)")

    rotors_raw = data["rotors"]
    if not isinstance(rotors_raw, list) or len(rotors_raw) < 4:
        raise ConfigError(f"{where}: rotors: expected a list of at least 4 rotors, got {rotors_raw!r}")
    rotors = []
    for k, r in enumerate(rotors_raw):
        w = f"{where}: rotors[{k}]"
        check_keys(w, r, _ROTOR_KEYS)
        miss = sorted(_ROTOR_KEYS - set(r))
        if miss:
            raise ConfigError(f"{w}: missing key '{miss[0]}'")
        spin = r["spin"]
        if isinstance(spin, bool) or spin not in (1, -1):
            raise ConfigError(f"{w}.spin: expected +1 (clockwise from above) or -1, got {spin!r}")
        rotors.append(Rotor(azimuth_deg=_num(f"{w}.azimuth_deg", r["azimuth_deg"]),
                            arm_m=_num(f"{w}.arm_m", r["arm_m"], positive=True), spin=int(spin)))

    lo = _num(f"{where}: rotor_speed_min_radps", data["rotor_speed_min_radps"], nonneg=True)
    hi = _num(f"{where}: rotor_speed_max_radps", data["rotor_speed_max_radps"], positive=True)
    if lo >= hi:
        raise ConfigError(f"{where}: rotor_speed_min_radps: {lo} must be < rotor_speed_max_radps ({hi})")
    name = data.get("name", Path(where).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: name: expected a non-empty string, got {name!r}")

    af = Airframe(
        name=name,
        mass_kg=_num(f"{where}: mass_kg", data["mass_kg"], positive=True),
        inertia_kgm2=inertia,
        rotors=tuple(rotors),
        lift_constant_n_per_radps2=_num(f"{where}: lift_constant_n_per_radps2",
                                        data["lift_constant_n_per_radps2"], positive=True),
        drag_torque_constant_nm_per_radps2=_num(f"{where}: drag_torque_constant_nm_per_radps2",
                                                data["drag_torque_constant_nm_per_radps2"], positive=True),
        rotor_inertia_kgm2=_num(f"{where}: rotor_inertia_kgm2", data["rotor_inertia_kgm2"], nonneg=True),
        rotor_speed_min_radps=lo,
        rotor_speed_max_radps=hi,
        motor_time_constant_s=_num(f"{where}: motor_time_constant_s", data["motor_time_constant_s"], nonneg=True),
        drag_coeff_nspm=_vec3(f"{where}: drag_coeff_nspm", data["drag_coeff_nspm"], nonneg=True),
        damping_torque_coeff_nmsprad=_vec3(f"{where}: damping_torque_coeff_nmsprad",
                                           data["damping_torque_coeff_nmsprad"]),
        channel_input_limit_radps2=_num(f"{where}: channel_input_limit_radps2",
                                        data["channel_input_limit_radps2"], positive=True),
        gravity_mps2=_num(f"{where}: gravity_mps2", data.get("gravity_mps2", 9.81), positive=True),
        battery=parse_battery_pack(f"{where}: battery", data["battery"]) if data.get("battery") is not None else None,
    )
    # The mixer must reach every wrench direction: rank 4 (e.g. not all rotors on one line).
    if np.linalg.matrix_rank(af.mixing_matrix()) < 4:
        raise ConfigError(f"{where}: rotors: the rotor table cannot produce independent roll, pitch "
                          "and yaw torques (mixing matrix rank < 4)")
    if af.max_thrust_n() <= af.weight_n():
        raise ConfigError(f"{where}: rotor_speed_max_radps: max thrust {af.max_thrust_n():.3g} N does "
                          f"not exceed the weight {af.weight_n():.3g} N (hover infeasible)")
    return af


def with_spin_layout(af: Airframe, layout: str, where: str = "spin layout") -> Airframe:
    """``af`` with its rotors' spin directions replaced by ``layout`` (``P``/``N`` per rotor in
    rotor order, as ``Airframe.spin_layout``), everything else unchanged; validated as a file is."""
    if (not isinstance(layout, str) or len(layout) != af.n_rotors
            or any(ch not in "PN" for ch in layout.upper())):
        raise ConfigError(f"{where}: expected {af.n_rotors} letters P (clockwise from above) or N "
                          f"(counter-clockwise), one per rotor, got {layout!r}")
    rotors = tuple(replace(r, spin=1 if ch == "P" else -1) for r, ch in zip(af.rotors, layout.upper()))
    new = replace(af, rotors=rotors)
    if np.linalg.matrix_rank(new.mixing_matrix()) < 4:
        raise ConfigError(f"{where}: {layout!r} cannot produce independent roll, pitch and yaw torques "
                          "(mixing matrix rank < 4)")
    return new


def load_airframe(name_or_path: str | Path) -> Airframe:
    """Load a built-in airframe by name (``contracts/airframes/<name>.yaml``) or a YAML path."""
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or "/" in s:
        path = Path(s)
    else:
        path = AIRFRAME_DIR / f"{s}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in AIRFRAME_DIR.glob("*.yaml"))
            raise ConfigError(f"airframe '{s}': unknown built-in airframe{did_you_mean(s, known)} "
                              f"(known: {', '.join(known)})")
    return parse_airframe(load_yaml_mapping(path), str(path))
