"""hexafleet ground station (``hexa-gcs``): missions, commands, parameters, status, ``.tlog``
logging and reports over the standard MAVLink ground link (README.md). Imports only
``contracts`` of the project, never ``simulator``, ``autopilot`` or ``fleet``: it speaks to a
vehicle as any ground station does, through the wire."""
