"""Mission logic as a pure core: flight plans, the flight manager's mode machine, PX4-style
failsafes, geofence and rally points. No sockets, clocks, logging or zenoh."""
