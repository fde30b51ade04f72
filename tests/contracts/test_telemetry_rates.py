"""contracts/ground/telemetry_rates.py against the contract it implements: the "default rate"
column of autopilot/GROUND_LINK.md's telemetry table, read from the document here, and the
message ids and names of MAVLink's common.xml (pymavlink)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from contracts.ground.dialect import mavlink2 as M
from contracts.ground.telemetry_rates import DEFAULT_INTERVALS_S, default_rates_hz

DOC = Path(__file__).resolve().parents[2] / "autopilot" / "GROUND_LINK.md"
ROW = re.compile(r"^\| ([A-Z_]+) \((\d+)\) \|.*\| ([^|]*) \|$")


def _table() -> dict[int, tuple[str, str]]:
    """Message id -> (name, default-rate cell) of the "Telemetry" section's table."""
    text = DOC.read_text()
    section = text[text.index("## Telemetry"):]
    section = section[:section.index("\n## ", 1)]
    rows = {}
    for line in section.splitlines():
        m = ROW.match(line.strip())
        if m:
            rows[int(m.group(2))] = (m.group(1), m.group(3).strip())
    return rows


def test_every_streamed_message_is_in_the_documented_table_at_its_rate():
    table = _table()
    assert len(table) >= 16, table
    for mid, interval in DEFAULT_INTERVALS_S.items():
        assert mid in table, f"message {mid} is streamed but not in GROUND_LINK.md's table"
        name, cell = table[mid]
        assert M.mavlink_map[mid].msgname == name                  # the document's id is common.xml's
        hz = re.match(r"([\d.]+) Hz", cell)
        assert hz is not None, (name, cell)
        assert 1.0 / interval == pytest.approx(float(hz.group(1))), (name, cell, interval)


def test_every_documented_stream_is_streamed():
    """Rows with a rate in Hz are streams; the rest (STATUSTEXT "on event") are not."""
    for mid, (name, cell) in _table().items():
        assert (re.match(r"[\d.]+ Hz", cell) is not None) == (mid in DEFAULT_INTERVALS_S), (name, cell)


def test_rates_by_name_are_the_inverse_intervals():
    rates = default_rates_hz()
    assert set(rates) == {name for name, _ in (_table()[mid] for mid in DEFAULT_INTERVALS_S)}
    assert rates["HEARTBEAT"] == 1.0 and rates["LOCAL_POSITION_NED"] == 20.0 and rates["HOME_POSITION"] == 0.5
