"""hexafleet contracts: what two sides share, at the bottom of the house
(every package may import it, it imports none of them: tests/layers/test_layers.py).

Simulator <-> autopilot (the lockstep link, ``LOCKSTEP.md``): ``lockstep_codec`` (every field,
and the one place where W/FLU <-> NED/FRD happens), ``mavlink_frame`` (framing), ``fleet_state``
(the typed state both ends speak), ``rotation`` (the attitude conventions).
Every side: ``scenario`` (the scenario schema), ``airframe`` and ``airframes/`` (the airframe
schema and files: the simulator's plant truth and the autopilot's own model both read it),
``config_error`` and ``config_values`` (one error type, one set of value checks).
Autopilot <-> ground station: ``mission`` (the mission model), ``mission_check``,
``mission_file`` (mission YAML) and ``ground/`` (the MAVLink dialect, item encoding, modes,
transfer timing, parameter ids, the sans-I/O step type).

Imports: the standard library, numpy, pymavlink and yaml (the schemas read YAML files); never
``simulator``, ``autopilot``, ``gcs`` or ``fleet`` (checked by tests/layers).
"""
