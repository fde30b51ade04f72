"""Test helper: put a message through real MAVLink 2 framing (pack, then parse) as a link would.

Parsing sets the header's source system/component and rounds floats to float32, so the
machines under test see exactly what a socket would deliver.
"""
from __future__ import annotations

from contracts.ground.dialect import mavlink2


def wire(msg, src_system: int, src_component: int):
    """``msg`` as received from (src_system, src_component) over MAVLink 2."""
    tx = mavlink2.MAVLink(None, srcSystem=src_system, srcComponent=src_component)
    rx = mavlink2.MAVLink(None)
    out = rx.parse_buffer(msg.pack(tx))
    assert out is not None and len(out) == 1, f"{msg.get_type()} did not survive framing"
    return out[0]
