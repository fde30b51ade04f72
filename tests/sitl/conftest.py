"""Fixtures for the SITL process tests: free ports (never fixed ones) for each test.

``ports(n)``: a ``Ports`` with n consecutive free lockstep ports and one more free port for the
Zenoh router (the block of n + 1 is searched together, so the router never lands inside the
lockstep range); no port is handed out twice in a session.
"""
from __future__ import annotations

import pytest

from sitl_harness import Ports, free_port_block


@pytest.fixture
def ports():
    def make(n: int) -> Ports:
        base = free_port_block(n + 1)
        return Ports(base=base, router_port=base + n)

    return make
