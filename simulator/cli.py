"""hexa-sim: the lockstep fleet simulator (being built, issue 2)."""
import sys


def main() -> int:
    print("hexa-sim: not built yet (the lockstep server lands with issue 2)", file=sys.stderr)
    return 2
