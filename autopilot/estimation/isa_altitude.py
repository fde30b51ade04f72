"""Barometric height from static pressure in the ISA troposphere (U.S. Standard Atmosphere
1976, ICAO Doc 7488: T0 = 288.15 K, lapse 6.5 K/km, p0 = 1013.25 hPa; valid below 11 km).

    h = T0 / L * (1 - (p / p0) ** (R L / (g0 M)))

The estimator fuses the height above the origin: ``height_above_reference_m(p, p_home)``.
"""
from __future__ import annotations

T0_K = 288.15
LAPSE_K_PER_M = 0.0065
P0_HPA = 1013.25
G0_MPS2 = 9.80665
MOLAR_MASS_KG_PER_MOL = 0.0289644
GAS_CONSTANT_J_PER_MOL_K = 8.3144598
_EXPONENT = GAS_CONSTANT_J_PER_MOL_K * LAPSE_K_PER_M / (G0_MPS2 * MOLAR_MASS_KG_PER_MOL)


def pressure_altitude_m(pressure_hpa: float) -> float:
    """ISA altitude [m] (geopotential) of a static pressure [hPa]."""
    return T0_K / LAPSE_K_PER_M * (1.0 - (pressure_hpa / P0_HPA) ** _EXPONENT)


def height_above_reference_m(pressure_hpa: float, reference_hpa: float) -> float:
    """Height [m, up] above the point where the static pressure is ``reference_hpa``."""
    return pressure_altitude_m(pressure_hpa) - pressure_altitude_m(reference_hpa)
