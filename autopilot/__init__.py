"""hexafleet autopilot: the paper's controllers (pure core) and the per-vehicle process."""
