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
