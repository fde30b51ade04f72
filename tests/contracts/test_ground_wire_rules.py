"""The small ground-link contracts against MAVLink's common.xml as pymavlink frames it:
STATUSTEXT chunking (contracts/ground/step.py), parameter ids and types
(contracts/ground/param_wire.py), addressing and the MAVLink 2 extensions
(contracts/ground/dialect.py). Every message goes through real framing (pack, then parse)."""
from __future__ import annotations

import pytest

from contracts.ground.dialect import AUTOPILOT_COMPID, addressed_to, mavlink2 as M, source
from contracts.ground.param_wire import PARAM_ID_CHARS, REAL32, param_name
from contracts.ground.step import EMPTY, STATUSTEXT_CHARS, Step, statustext


def _wire(msg, sysid: int = 1, compid: int = 1):
    out = M.MAVLink(None).parse_buffer(msg.pack(M.MAVLink(None, srcSystem=sysid, srcComponent=compid)))
    assert out is not None and len(out) == 1
    return out[0]


def _text(m) -> str:
    raw = m.text if isinstance(m.text, bytes) else m.text.encode()
    return raw.split(b"\0", 1)[0].decode()


def test_statustext_up_to_one_chunk_is_one_message_with_id_zero():
    """common.xml STATUSTEXT: text char[50]; id 0 = the only chunk, to be shown at once."""
    assert STATUSTEXT_CHARS == 50
    for text in ("armed", "x" * 50):
        (m,) = statustext(text, M.MAV_SEVERITY_WARNING)
        w = _wire(m)
        assert (w.severity, w.id, w.chunk_seq, _text(w)) == (M.MAV_SEVERITY_WARNING, 0, 0, text)


def test_a_long_statustext_is_chunked_with_one_id_and_rising_chunk_seq():
    text = "".join(chr(ord("a") + k % 26) for k in range(123))
    parts = [_wire(m) for m in statustext(text)]
    assert [len(_text(p)) for p in parts] == [50, 50, 23]       # the short last chunk ends the text
    assert {p.id for p in parts} == {1} and [p.chunk_seq for p in parts] == [0, 1, 2]
    assert "".join(_text(p) for p in parts) == text
    assert {p.severity for p in parts} == {M.MAV_SEVERITY_ERROR}     # the default: a rejection's reason
    assert {p.id for p in map(_wire, statustext(text, text_id=77))} == {77}


def test_statustext_is_ascii_on_the_wire():
    (m,) = statustext("Δv too high")
    assert _text(_wire(m)) == "?v too high"


def test_steps_add_in_order():
    a = Step(statustext("one"), ("e1",))
    b = Step(statustext("two"), ("e2", "e3"))
    s = a + EMPTY + b
    assert [_text(m) for m in s.messages] == ["one", "two"] and s.events == ("e1", "e2", "e3")


def test_parameter_ids_of_sixteen_characters_travel_without_a_terminator():
    """common.xml PARAM_VALUE.param_id: char[16], NUL-terminated only when shorter."""
    assert PARAM_ID_CHARS == 16 and REAL32 == 9                 # MAV_PARAM_TYPE_REAL32 = 9
    for name in ("NAV_DLL_ACT", "ABCDEFGHIJKLMNOP"):
        w = _wire(M.MAVLink_param_value_message(name.encode(), 2.5, REAL32, 40, 3))
        assert param_name(w.param_id) == name and w.param_type == REAL32 and w.param_value == 2.5
    assert param_name(b"COM_DL_LOSS_T\0\0\0") == "COM_DL_LOSS_T" and param_name("GF_ACTION\0junk") == "GF_ACTION"


def test_addressing_accepts_own_or_broadcast_system_and_component():
    def cmd(ts, tc):
        return _wire(M.MAVLink_command_long_message(ts, tc, 400, 0, 1, 0, 0, 0, 0, 0, 0), 255, 190)
    assert AUTOPILOT_COMPID == 1
    for ts, tc, ok in ((3, 1, True), (0, 1, True), (3, 0, True), (0, 0, True), (2, 1, False), (3, 25, False)):
        assert addressed_to(cmd(ts, tc), 3, AUTOPILOT_COMPID) is ok, (ts, tc)
    assert addressed_to(_wire(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)), 3, 1)   # no target fields: everyone
    assert source(cmd(3, 1)) == (255, 190)


def test_mavlink2_extensions_survive_the_wire():
    """MISSION_COUNT.mission_type is a MAVLink 2 extension: lost on a MAVLink 1 link."""
    w = _wire(M.MAVLink_mission_count_message(1, 1, 4, M.MAV_MISSION_TYPE_RALLY))
    assert w.mission_type == 2 and w.get_msgbuf()[0] == 0xFD                 # RALLY = 2; MAVLink 2 magic


@pytest.mark.parametrize("kind, value", [("MISSION", 0), ("FENCE", 1), ("RALLY", 2), ("ALL", 255)])
def test_mission_types_are_common_xmls(kind, value):
    from contracts.ground import mission_transfer
    assert getattr(mission_transfer, kind) == value
