"""hexa-gcs: the command-line ground station (issue 5: not built yet)."""
import sys


def main() -> int:
    print("hexa-gcs: not built yet (the ground station lands with issue 5)", file=sys.stderr)
    return 2
