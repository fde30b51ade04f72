"""Fixtures for the SITL process tests: free ports (never fixed ones) for each test.

``ports(n)``: a ``Ports`` with n consecutive free lockstep ports and one more free port for the
Zenoh router (the block of n + 1 is searched together, so the router never lands inside the
lockstep range); no port is handed out twice in a session.

``sitl_runs``: the SITL equivalence variants flown once per session through real processes (and
their in-process runs), shared read-only by the modules that compare them.

``shared_fleet``: ``get()`` -> one running paper fleet shared by the tests that only look at it
(test_fork_server.py, test_sitl_faults.py) and then ended by the one that kills an autopilot.
"""
from __future__ import annotations

import pytest

from sitl_harness import Ports, SharedFleet, SitlRuns, free_port_block


@pytest.fixture
def ports():
    def make(n: int) -> Ports:
        base = free_port_block(n + 1)
        return Ports(base=base, router_port=base + n)

    return make


@pytest.fixture(scope="session")
def sitl_runs(tmp_path_factory) -> SitlRuns:
    """The SITL equivalence variants (sitl_harness.SITL_VARIANTS), each flown once per session
    and shared by the modules that read them (test_sitl_equivalence.py, test_sitl_bus_modes.py)."""
    return SitlRuns(tmp_path_factory.mktemp("sitl-runs"))


@pytest.fixture(scope="session")
def shared_fleet(tmp_path_factory):
    fleet = SharedFleet(tmp_path_factory.mktemp("shared-fleet"))
    try:
        yield fleet
    finally:
        fleet.close()
