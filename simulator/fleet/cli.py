"""hexa-fleet: run a scenario in process or through the SITL processes."""
import sys


def main() -> int:
    print("hexa-fleet: not built yet (the in-process runner lands with issue 3)", file=sys.stderr)
    return 2
