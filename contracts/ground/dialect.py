"""The one import of pymavlink's MAVLink 2 ``common`` dialect for the ground link (pure).

pymavlink needs ``MAVLINK20=1`` in the environment before import for MAVLink 2 framing and the
``mission_type`` extension fields (docs/protocols.md §2). Every ground-link module imports
``mavlink2`` from here so that the variable is always set first.

Addressing rules (docs/protocols.md §2): replies go to the requester's
system/component; a vehicle accepts ``target_system`` equal to its own id (0 = broadcast is
accepted too) and ``target_component`` 0 or its own component id (1 = autopilot).
"""
from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402  (env var must be set first)

Message = mavlink2.MAVLink_message

#: MAVLink component id of an autopilot; MAVSDK treats only component 1 as the autopilot.
AUTOPILOT_COMPID = 1


def addressed_to(msg: Message, sysid: int, compid: int) -> bool:
    """True when ``msg`` targets this vehicle (system ``sysid`` or 0; component 0 or ``compid``)."""
    ts = getattr(msg, "target_system", 0)
    tc = getattr(msg, "target_component", 0)
    return ts in (0, sysid) and tc in (0, compid)


def source(msg: Message) -> tuple[int, int]:
    """(system id, component id) of the sender, from the MAVLink header."""
    return msg.get_srcSystem(), msg.get_srcComponent()


__all__ = ["mavlink2", "Message", "AUTOPILOT_COMPID", "addressed_to", "source"]
