"""A vehicle's battery pack as its airframe describes it, and a scenario's per-vehicle override.

Airframe YAML (``battery:`` of a rigid airframe; units in the key names)::

    battery:
      cells: 4                        # cells in series
      capacity_mah: 5000              # rated capacity [mAh]
      internal_resistance_ohm: 0.03   # whole pack (cells + leads + connectors) [ohm]
      ocv_per_cell_v: [[0.0, 3.27], ..., [1.0, 4.20]]   # open-circuit voltage of one cell [V]
                                      # against state of charge [0..1]: from soc 0 to soc 1,
                                      # both strictly increasing (a monotone curve)
      drive_efficiency: 0.75          # rotor shaft power / electrical power into the ESCs (0, 1]
      avionics_current_a: 0.3         # constant draw of everything else (flight controller,
                                      # GNSS, radios) at the pack's terminals [A]

Scenario ``vehicles:`` entry (``battery:``; only these two keys)::

    - {position_m: [0, 0, 0], battery: {capacity_mah: 300, initial_soc: 0.6}}

``capacity_mah`` replaces the airframe's for that vehicle; ``initial_soc`` (0, 1] is the state of
charge at t = 0 (default 1, a full pack). Every error is one ``ConfigError`` line naming the
file, the key and the reason. The model that uses these numbers: ``simulator/battery.py``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from contracts.config_error import ConfigError
from contracts.config_values import check_keys
from contracts.config_values import number as _num

#: BATTERY_STATUS carries the pack voltage in voltages[0] as uint16 mV (65535 = unknown)
MAX_PACK_VOLTAGE_V = 65.534
MAH_TO_C = 3.6  # 1 mAh = 3.6 C


@dataclass(frozen=True)
class BatteryPack:
    """One vehicle type's pack (module docstring for the meaning of each field)."""

    cells: int
    capacity_mah: float
    internal_resistance_ohm: float
    ocv_per_cell_v: tuple[tuple[float, float], ...]
    drive_efficiency: float
    avionics_current_a: float

    @property
    def capacity_c(self) -> float:
        """Rated capacity [C]."""
        return self.capacity_mah * MAH_TO_C


@dataclass(frozen=True)
class BatteryOverride:
    """A scenario vehicle's pack: its capacity (None = the airframe's) and its charge at t = 0."""

    capacity_mah: float | None = None
    initial_soc: float = 1.0


_PACK_KEYS = {"cells", "capacity_mah", "internal_resistance_ohm", "ocv_per_cell_v", "drive_efficiency",
              "avionics_current_a"}
_OVERRIDE_KEYS = {"capacity_mah", "initial_soc"}


def _ocv_curve(where: str, raw: Any) -> tuple[tuple[float, float], ...]:
    w = f"{where}.ocv_per_cell_v"
    if not isinstance(raw, list) or len(raw) < 2:
        raise ConfigError(f"{w}: expected a list of at least 2 [soc, volts] pairs, got {raw!r}")
    pts = []
    for k, p in enumerate(raw):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise ConfigError(f"{w}[{k}]: expected a [soc, volts] pair, got {p!r}")
        pts.append((_num(f"{w}[{k}] soc", p[0]), _num(f"{w}[{k}] volts", p[1], positive=True)))
    if pts[0][0] != 0.0 or pts[-1][0] != 1.0:
        raise ConfigError(f"{w}: the curve must run from soc 0 to soc 1, got {pts[0][0]} .. {pts[-1][0]}")
    for k in range(1, len(pts)):
        (s0, v0), (s1, v1) = pts[k - 1], pts[k]
        if s1 <= s0:
            raise ConfigError(f"{w}[{k}]: soc {s1} does not increase (after {s0})")
        if v1 <= v0:
            raise ConfigError(f"{w}[{k}]: {v1} V at soc {s1} is not above {v0} V at soc {s0} "
                              "(the open-circuit voltage must rise with the charge: a monotone curve)")
    return tuple(pts)


def parse_battery_pack(where: str, d: Any) -> BatteryPack:
    """Validate an airframe's ``battery`` mapping; ``where`` names the file and key."""
    check_keys(where, d, _PACK_KEYS)
    missing = sorted(_PACK_KEYS - set(d))
    if missing:
        raise ConfigError(f"{where}: missing key '{missing[0]}'")
    cells = d["cells"]
    if isinstance(cells, bool) or not isinstance(cells, int) or cells < 1:
        raise ConfigError(f"{where}.cells: expected a whole number of cells in series >= 1, got {cells!r}")
    curve = _ocv_curve(where, d["ocv_per_cell_v"])
    if cells * curve[-1][1] > MAX_PACK_VOLTAGE_V:
        raise ConfigError(f"{where}.cells: a full pack of {cells} cells is {cells * curve[-1][1]:.3f} V, more than "
                          f"BATTERY_STATUS carries ({MAX_PACK_VOLTAGE_V} V)")
    eta = _num(f"{where}.drive_efficiency", d["drive_efficiency"], positive=True)
    if eta > 1.0:
        raise ConfigError(f"{where}.drive_efficiency: must be in (0, 1] (rotor power / electrical power), got {eta}")
    return BatteryPack(cells=cells,
                       capacity_mah=_num(f"{where}.capacity_mah", d["capacity_mah"], positive=True),
                       internal_resistance_ohm=_num(f"{where}.internal_resistance_ohm", d["internal_resistance_ohm"],
                                                    nonneg=True),
                       ocv_per_cell_v=curve, drive_efficiency=eta,
                       avionics_current_a=_num(f"{where}.avionics_current_a", d["avionics_current_a"], nonneg=True))


def parse_battery_override(where: str, d: Any) -> BatteryOverride:
    """Validate a scenario vehicle's ``battery`` mapping (``capacity_mah``, ``initial_soc`` only)."""
    check_keys(where, d, _OVERRIDE_KEYS)
    cap = d.get("capacity_mah")
    if cap is not None:
        cap = _num(f"{where}.capacity_mah", cap, positive=True)
    soc = _num(f"{where}.initial_soc", d.get("initial_soc", 1.0), positive=True)
    if soc > 1.0:
        raise ConfigError(f"{where}.initial_soc: must be in (0, 1] (1 = full), got {soc}")
    return BatteryOverride(capacity_mah=cap, initial_soc=soc)
