"""hexafleet simulator (``hexa-sim``): the fleet plants (rigid six-rotor, the paper's decoupled
channels), disturbances and noise, and the lockstep MAVLink HIL server (contract:
contracts/LOCKSTEP.md). Imports only ``contracts`` of the project, never ``autopilot``, ``gcs``
or ``fleet``."""
