"""How parameters travel on the ground link, for both ends (docs/protocols.md §6): ids of at
most 16 ASCII characters, NUL-padded on the wire; every value REAL32 (MAVSDK decodes INT types
bytewise for non-ArduPilot autopilots)."""
from __future__ import annotations

from contracts.ground.dialect import mavlink2

PARAM_ID_CHARS = 16
REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32


def param_name(raw: str | bytes) -> str:
    """param_id as a str: bytes decoded, NUL padding stripped."""
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else raw
    return text.split("\x00", 1)[0]
