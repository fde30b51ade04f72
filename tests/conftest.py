"""Suite-wide setup: the session caches Python bytecode, for itself and every process it starts.

Where PYTHONDONTWRITEBYTECODE is set, each process the suite starts (every hexa-sim, launcher,
fork server, router and ground-station CLI: a few hundred) would compile the project's sources
again, and pytest would rewrite every test module again on every run. Here the interpreter may
write its ``__pycache__`` (ignored by git; fleet/sweep.py's code version skips it), so only the
first process compiles a module. Nothing a test checks depends on where bytecode comes from:
Python recompiles a module whose source is newer than its cache.
"""
import os
import sys

sys.dont_write_bytecode = False
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
