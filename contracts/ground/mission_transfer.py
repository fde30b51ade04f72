"""What both ends of the MAVLink mission protocol share: the plan types and the transfer timing
(docs/protocols.md §5). The vehicle's machine is autopilot/ground/mission_protocol.py, the
ground station's gcs/mission_client.py; each keeps its own policy (plan size, stored types)."""
from __future__ import annotations

from contracts.ground.dialect import mavlink2

#: wait for the next item before re-requesting it [s] (docs/protocols.md §5: 250 ms per item).
ITEM_TIMEOUT_S = 0.25
#: a transfer without progress for this long is over [s] (docs/protocols.md §5: 1500 ms).
TRANSFER_TIMEOUT_S = 1.5
#: re-requests of one item before the upload is cancelled.
MAX_RETRIES = 5

MISSION = mavlink2.MAV_MISSION_TYPE_MISSION
FENCE = mavlink2.MAV_MISSION_TYPE_FENCE
RALLY = mavlink2.MAV_MISSION_TYPE_RALLY
ALL = mavlink2.MAV_MISSION_TYPE_ALL
