"""The `hexa-gcs wait` progress line says what its mission time is: a countdown to the helix
through take-off and entry, then the time since the helix start; unknown numbers are '-', not 'nan'."""
from __future__ import annotations

import math

from gcs.progress import FleetProgress, mission_text


def test_mission_time_in_words():
    assert mission_text(-3.2) == "helix in  3.20 s (take-off, entry)"
    assert mission_text(0.0) == "helix start   +0.00 s"
    assert mission_text(12.345) == "helix start  +12.35 s"
    assert mission_text(math.nan) == "helix start       - s"


def test_the_line_uses_the_least_advanced_vehicle_and_shows_no_nan():
    p = FleetProgress([1, 2])
    assert "nan" not in p.line(1.0, None)
    p.sim_s, p.mission_s = {1: 5.0, 2: 6.0}, {1: -1.5, 2: 0.5}
    line = p.line(2.0, 1.0)
    assert line.startswith("sim    5.00 s  helix in  1.50 s (take-off, entry)  real-time x 2.0  ")
    assert line.endswith("complete 0/2")


def test_a_plan_that_ended_keeps_its_last_mission_time():
    from contracts.ground.dialect import mavlink2 as M
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)

    def t_mis(v: float):
        m = M.MAVLink_named_value_float_message(1000, b"T_MIS", v)
        return mav.parse_char(m.pack(mav))

    p = FleetProgress([1])
    p.fold(t_mis(0.0))
    assert p.mission_s[1] == 0.0                      # not started yet: 0
    for v in (-3.0, 12.5, 0.0):                      # counting down, on the helix, then landed (plan gone)
        p.fold(t_mis(v))
    assert p.mission_s[1] == 12.5
