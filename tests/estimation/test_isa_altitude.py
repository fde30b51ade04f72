"""ISA pressure altitude against the U.S. Standard Atmosphere 1976 table (NOAA/NASA/USAF,
NOAA-S/T 76-1562, table I: pressure at geopotential altitude)."""
from __future__ import annotations

import pytest

from autopilot.estimation.isa_altitude import height_above_reference_m, pressure_altitude_m

# geopotential altitude [m] -> pressure [hPa], U.S. Standard Atmosphere 1976
TABLE = [(0.0, 1013.25), (1000.0, 898.746), (2000.0, 794.952), (5000.0, 540.197), (11000.0, 226.320)]


@pytest.mark.parametrize("altitude_m,pressure_hpa", TABLE)
def test_pressure_altitude_matches_the_standard_atmosphere(altitude_m, pressure_hpa):
    assert pressure_altitude_m(pressure_hpa) == pytest.approx(altitude_m, abs=1.0)


def test_one_pascal_is_about_8_cm_near_sea_level():
    # dp/dh = -rho0 g0 = -12.01 Pa/m at sea level
    h = height_above_reference_m(1013.25 - 0.01, 1013.25)
    assert h == pytest.approx(1.0 / (1.225 * 9.80665), rel=1e-3)
