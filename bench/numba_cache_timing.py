"""Cold and cached compile times of numba kernels, each measured in a fresh interpreter.

``compile_figures(child, root)`` runs the Python source ``child`` (which prints one JSON object)
twice with an empty ``NUMBA_CACHE_DIR``: the first run compiles cold and fills the cache, the
second loads from it; returns {"cold": ..., "cache_load": ...}. Shared by the benches that
report a kernel's start-up cost (bench_controller.py, bench_estimator.py)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path


def compile_figures(child: str, root: Path) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        res = {}
        for label in ("cold", "cache_load"):
            r = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, env=env,
                               cwd=root, check=True)
            res[label] = json.loads(r.stdout)
    return res
