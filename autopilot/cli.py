"""hexa-autopilot: one vehicle's autopilot process (issue 4: not built yet)."""
import sys


def main() -> int:
    print("hexa-autopilot: not built yet (the per-vehicle autopilot process lands with issue 4)", file=sys.stderr)
    return 2
