"""The autopilot's link modules stay light: the lockstep client, the fleet bus, the neighbour
messages and the ground link import neither scipy nor the JIT. numba is welcome in the
autopilot for the compiled controller (autopilot/control/compiled_controller.py), but it comes
with ~60 MB of LLVM and, when scipy is installed, scipy too (numba's own version check imports
it): modules that only move bytes must not pull that in, so tools and tests built on them stay
cheap and the cost is paid only where the controller runs. Checked in a fresh interpreter."""
from __future__ import annotations

import subprocess
import sys

LINK_MODULES = ("autopilot.lockstep_client", "autopilot.bus.fleet_bus", "autopilot.bus.neighbour_inbox",
                "autopilot.bus.neighbour_message", "autopilot.ground.link")


def test_link_modules_import_neither_scipy_nor_numba():
    code = (f"import sys; import {', '.join(LINK_MODULES)}; print(sorted({{m.split('.')[0] for m in sys.modules "
            "if m.split('.')[0] in ('numba', 'llvmlite', 'scipy')}))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout
