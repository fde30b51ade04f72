"""The autopilot process stays light: what it imports for the lockstep link, the fleet bus and
the ground link never pulls in numba (the simulator's JIT; ~57 MB resident on its own), so an
autopilot stays inside its 80 MB budget (issue 4). Checked in a fresh interpreter."""
from __future__ import annotations

import subprocess
import sys


def test_autopilot_modules_do_not_import_numba():
    code = ("import sys; import autopilot.cli, autopilot.sitl_vehicle, autopilot.ground_link, autopilot.fleet_bus, "
            "autopilot.lockstep_client; print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numba', 'llvmlite', 'scipy')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout
