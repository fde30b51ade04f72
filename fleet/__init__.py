"""hexafleet fleet layer (``hexa-fleet``), the top of the house: the SITL launcher (Zenoh
router, simulator, autopilots; process handling), ``up``/``down``, the in-process runners, run
reports, plots and history. The only package that may import ``simulator``, ``autopilot`` and
``gcs`` together (and ``contracts``); nothing imports it."""
