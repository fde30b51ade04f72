"""MAVLink 2 ground-link protocols of the autopilot as sans-I/O state machines (pure).

Modules: ``mission_items`` (Mission <-> MISSION_ITEM_INT, see MISSION_ITEMS.md),
``mission_protocol`` (vehicle side of upload/download/clear/set-current), ``param_protocol``,
``command_protocol`` (COMMAND_LONG/INT -> COMMAND_ACK) and ``modes`` (PX4 custom_mode layout,
HEARTBEAT fields). No sockets, clocks or threads: time is an argument.
"""
