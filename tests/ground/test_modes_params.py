"""PX4 custom_mode layout, HEARTBEAT fields, and the parameter protocol."""
from __future__ import annotations

import math

import pytest
from ground_wire import wire

from autopilot.ground.param_protocol import ParamEntry, ParamServer
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.modes import FlightMode, base_mode, custom_mode, heartbeat, mode_from_custom

GCS = (255, 190)


def test_custom_mode_layout_by_hand():
    assert custom_mode(FlightMode.MISSION) == 0x04040000          # 4 << 16 | 4 << 24
    assert custom_mode(FlightMode.HOLD) == (4 << 16) + (3 << 24) == 50593792
    for m in FlightMode:
        assert mode_from_custom(custom_mode(m)) is m
    assert mode_from_custom(3 << 16) is None                      # POSCTL is not ours


def test_heartbeat_fields():
    hb = wire(heartbeat(True, FlightMode.MISSION), 1, 1)
    assert (hb.type, hb.autopilot) == (13, 0)
    assert hb.base_mode & 128 and hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.custom_mode == 0x04040000 and hb.system_status == M.MAV_STATE_ACTIVE
    assert not base_mode(False, FlightMode.READY) & 128
    assert wire(heartbeat(False, FlightMode.READY), 1, 1).system_status == M.MAV_STATE_STANDBY
    assert heartbeat(True, FlightMode.LAND, faulted=True).system_status == M.MAV_STATE_CRITICAL


class Table:
    """A tiny table in the shape the ParamServer expects; the setter refuses 13.0 for KP."""

    def __init__(self):
        self.values = {"CTL_KP": 2.0, "CTL_ETA": 0.5, "SYSID_THISMAV": 1.0}
        self.bounds = {"CTL_KP": (0.0, 10.0), "CTL_ETA": (0.01, 1.0), "SYSID_THISMAV": (1.0, 250.0)}

    def entries(self):
        return [ParamEntry(n, v, *self.bounds[n]) for n, v in self.values.items()]

    def set(self, name, value):
        if name == "SYSID_THISMAV":
            return "read-only at run time"
        self.values[name] = value
        return None


def server():
    t = Table()
    return t, ParamServer(1, t.entries, t.set)


def test_request_list_streams_every_value_with_count_and_index():
    _, s = server()
    out = [wire(m, 1, 1) for m in s.handle(wire(M.MAVLink_param_request_list_message(1, 1), *GCS), 0.0).messages]
    assert [(m.param_id, m.param_value, m.param_count, m.param_index, m.param_type) for m in out] == [
        ("CTL_KP", 2.0, 3, 0, M.MAV_PARAM_TYPE_REAL32), ("CTL_ETA", pytest.approx(0.5), 3, 1, 9),
        ("SYSID_THISMAV", 1.0, 3, 2, 9)]


def test_read_by_id_and_by_index_and_unknown():
    _, s = server()
    by_id = s.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"CTL_ETA", -1), *GCS), 0.0).messages
    assert [(wire(m, 1, 1).param_id, m.param_index) for m in by_id] == [("CTL_ETA", 1)]
    by_ix = wire(s.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"", 2), *GCS), 0.0).messages[0], 1, 1)
    assert by_ix.param_id == "SYSID_THISMAV"
    none = s.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"NOPE", -1), *GCS), 0.0).messages
    assert [m.get_type() for m in none] == ["STATUSTEXT"]


def _set(s, name, value):
    return [wire(m, 1, 1) for m in
            s.handle(wire(M.MAVLink_param_set_message(1, 1, name, value, 9), *GCS), 0.0).messages]


def test_set_answers_new_value_and_changes_table():
    t, s = server()
    out = _set(s, b"CTL_KP", 4.5)
    assert [(m.get_type(), m.param_value, m.param_index) for m in out] == [("PARAM_VALUE", 4.5, 0)]
    assert t.values["CTL_KP"] == 4.5


@pytest.mark.parametrize("name,value,word", [(b"CTL_KP", 11.0, "outside"), (b"CTL_KP", math.nan, "not finite"),
                                             (b"CTL_KP", math.inf, "not finite"),
                                             (b"SYSID_THISMAV", 3.0, "read-only")])
def test_rejected_set_keeps_old_value_and_says_why(name, value, word):
    t, s = server()
    old = dict(t.values)
    out = _set(s, name, value)
    assert [m.get_type() for m in out] == ["STATUSTEXT", "PARAM_VALUE"]
    assert word in out[0].text
    assert out[1].param_value == old[name.decode()] and t.values == old


def test_unknown_set_only_says_why_and_targets_filtered():
    t, s = server()
    out = _set(s, b"FOO", 1.0)
    assert [m.get_type() for m in out] == ["STATUSTEXT"] and "unknown" in out[0].text
    assert s.handle(wire(M.MAVLink_param_request_list_message(2, 1), *GCS), 0.0).messages == ()


def test_long_names_refused_at_construction():
    with pytest.raises(ValueError):
        ParamServer(1, lambda: [ParamEntry("A" * 17, 0.0, 0.0, 1.0)], lambda n, v: None)
