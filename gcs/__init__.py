"""hexafleet ground station command-line tools."""
