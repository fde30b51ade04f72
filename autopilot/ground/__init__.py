"""The vehicle's MAVLink 2 ground-link protocols as sans-I/O state machines (pure).

Modules: ``mission_protocol`` (vehicle side of upload/download/clear/set-current),
``param_protocol`` and ``command_protocol`` (COMMAND_LONG/INT -> COMMAND_ACK). What the ground
station shares with them (item encoding, modes, timing, parameter ids, the step type) is in
``contracts.ground``. No sockets, clocks or threads: time is an argument.
"""
