"""The ground link's shared wire facts, for the vehicle (autopilot/ground) and the ground
station (gcs) alike: ``dialect`` (the one pymavlink MAVLink 2 import, addressing), ``step``
(the sans-I/O step both sides' machines return), ``mission_items`` (Mission <-> MISSION_ITEM_INT,
``MISSION_ITEMS.md``), ``mission_transfer`` (plan types, timeouts, retries), ``modes`` (PX4
custom_mode layout, HEARTBEAT fields) and ``param_wire`` (parameter ids and value type)."""
