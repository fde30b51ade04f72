"""contracts/battery_pack.py: the airframe's pack and a scenario's override, against what they
describe (a 4S LiPo of 5000 mAh whose curve runs from 3.27 V empty to 4.20 V full per cell, as
the module and the airframe document it), unit physics (1 mAh = 3.6 C), the BATTERY_STATUS wire
limit (uint16 mV, UINT16_MAX = unknown) and every documented refusal."""
from __future__ import annotations

import math

import pytest

from contracts.airframe import load_airframe
from contracts.battery_pack import BatteryOverride, parse_battery_pack, parse_battery_override
from contracts.config_error import ConfigError


def _pack(**changes) -> dict:
    d = {"cells": 4, "capacity_mah": 5000, "internal_resistance_ohm": 0.03,
         "ocv_per_cell_v": [[0.0, 3.27], [0.5, 3.84], [1.0, 4.20]], "drive_efficiency": 0.75,
         "avionics_current_a": 0.3}
    d.update(changes)
    return {k: v for k, v in d.items() if v is not None}


def test_the_airframes_pack_is_the_documented_4s_5000_mah_lipo():
    b = load_airframe("hexa_2kg").battery
    assert b is not None and b.cells == 4 and b.capacity_mah == 5000.0
    assert b.ocv_per_cell_v[0] == (0.0, 3.27) and b.ocv_per_cell_v[-1] == (1.0, 4.20)
    assert b.cells * b.ocv_per_cell_v[-1][1] == pytest.approx(16.8)    # a full 4S LiPo: 4 x 4.20 V
    assert all(s1 > s0 and v1 > v0 for (s0, v0), (s1, v1) in zip(b.ocv_per_cell_v, b.ocv_per_cell_v[1:]))
    assert b.capacity_c == pytest.approx(5000 * 1e-3 * 3600)           # 5 Ah x 3600 s/h = 18 000 C
    assert (b.internal_resistance_ohm, b.drive_efficiency, b.avionics_current_a) == (0.03, 0.75, 0.3)


def test_a_valid_mapping_parses_to_its_values():
    b = parse_battery_pack("af.yaml: battery", _pack(drive_efficiency=1.0, internal_resistance_ohm=0))
    assert b.ocv_per_cell_v == ((0.0, 3.27), (0.5, 3.84), (1.0, 4.20))
    assert b.drive_efficiency == 1.0 and b.internal_resistance_ohm == 0.0


@pytest.mark.parametrize("changes, message", [
    ({"cells": 0}, "cells: expected a whole number of cells in series >= 1, got 0"),
    ({"cells": True}, "cells: expected a whole number of cells in series >= 1, got True"),
    ({"cells": 4.0}, "cells: expected a whole number of cells in series >= 1, got 4.0"),
    ({"ocv_per_cell_v": [[0.0, 3.3]]}, "ocv_per_cell_v: expected a list of at least 2 [soc, volts] pairs"),
    ({"ocv_per_cell_v": [[0.0, 3.3], [1.0]]}, "ocv_per_cell_v[1]: expected a [soc, volts] pair"),
    ({"ocv_per_cell_v": [[0.1, 3.3], [1.0, 4.2]]}, "the curve must run from soc 0 to soc 1, got 0.1 .. 1.0"),
    ({"ocv_per_cell_v": [[0.0, 3.3], [0.9, 4.2]]}, "the curve must run from soc 0 to soc 1, got 0.0 .. 0.9"),
    ({"ocv_per_cell_v": [[0.0, 3.3], [0.5, 3.8], [0.5, 3.9], [1.0, 4.2]]}, "ocv_per_cell_v[2]: soc 0.5 does not increase"),
    ({"ocv_per_cell_v": [[0.0, 3.3], [0.5, 3.8], [1.0, 3.8]]}, "ocv_per_cell_v[2]: 3.8 V at soc 1.0 is not above 3.8 V"),
    ({"ocv_per_cell_v": [[0.0, 0.0], [1.0, 4.2]]}, "ocv_per_cell_v[0] volts: must be > 0"),
    ({"drive_efficiency": 1.2}, "drive_efficiency: must be in (0, 1]"),
    ({"drive_efficiency": 0}, "drive_efficiency: must be > 0"),
    ({"capacity_mah": -5}, "capacity_mah: must be > 0"),
    ({"internal_resistance_ohm": -0.01}, "internal_resistance_ohm: must be >= 0"),
    ({"avionics_current_a": math.nan}, "avionics_current_a: expected a finite number"),
    ({"avionics_current_a": None}, "missing key 'avionics_current_a'"),
    ({"chemistry": "LiPo"}, "unknown key 'chemistry'"),
])
def test_each_refusal_is_one_line_naming_the_key(changes, message):
    with pytest.raises(ConfigError) as info:
        parse_battery_pack("af.yaml: battery", _pack(**changes))
    text = str(info.value)
    assert text.startswith("af.yaml: battery") and message in text and "\n" not in text, text


def test_the_full_pack_voltage_must_fit_battery_status():
    """voltages[0] is uint16 mV with 65535 meaning unknown: at most 65.534 V. 15 cells of 4.20 V
    (63.0 V) fit, 16 (67.2 V) do not."""
    assert parse_battery_pack("b", _pack(cells=15)).cells == 15
    with pytest.raises(ConfigError, match=r"b\.cells: a full pack of 16 cells is 67\.200 V, more than BATTERY_STATUS"):
        parse_battery_pack("b", _pack(cells=16))


def test_the_scenario_override_holds_capacity_and_initial_charge_only():
    assert parse_battery_override("s", {}) == BatteryOverride(None, 1.0)
    assert parse_battery_override("s", {"capacity_mah": 300, "initial_soc": 0.6}) == BatteryOverride(300.0, 0.6)
    assert parse_battery_override("s", {"initial_soc": 1}).initial_soc == 1.0
    for d, message in (({"initial_soc": 0}, "initial_soc: must be > 0"),
                       ({"initial_soc": 1.01}, "initial_soc: must be in (0, 1] (1 = full), got 1.01"),
                       ({"capacity_mah": 0}, "capacity_mah: must be > 0"),
                       ({"cells": 3}, "unknown key 'cells'")):
        with pytest.raises(ConfigError) as info:
            parse_battery_override("s.yaml: vehicles[1].battery", d)
        assert str(info.value).startswith("s.yaml: vehicles[1].battery") and message in str(info.value)
