"""Tests of the bottom layer (contracts/): wire formats and schemas. The MAVLink framing helper
``ground_wire`` lives with the ground-link tests; its folder goes on the import path here too."""
import sys
from pathlib import Path

_GROUND = str(Path(__file__).resolve().parents[1] / "ground")
if _GROUND not in sys.path:
    sys.path.insert(0, _GROUND)
