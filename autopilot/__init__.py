"""hexafleet autopilot (``hexa-autopilot``, one process per vehicle): the paper's controllers as
a pure core (``core/``), the lockstep client, the Zenoh fleet bus, the MAVLink ground link
(``ground/``, GROUND_LINK.md) and the flight manager. Imports only ``contracts`` of the project,
never ``simulator``, ``gcs`` or ``fleet``: the vehicle model it needs comes from its parameters
and the airframe file it reads itself (scenario ``controller.airframe``)."""
