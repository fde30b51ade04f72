"""Fixtures for the fleet-bus tests: one router subprocess per module on a free loopback port,
FleetBus peers in subprocesses; everything is torn down (terminate -> kill) even on failure."""
from __future__ import annotations

import re

import pytest

from bus_harness import Peer
from fleet.zenoh_router import RouterProcess


@pytest.fixture(scope="module")
def router():
    with RouterProcess(ready_timeout_s=15.0) as r:
        yield r
    assert r.returncode == 0, r.stderr_text()


@pytest.fixture
def fleet(request) -> str:
    """A fleet name unique to the test, so tests sharing the router never see each other."""
    return re.sub(r"[^A-Za-z0-9_]", "_", request.node.name)


@pytest.fixture
def spawn(router):
    peers: list[Peer] = []

    def make(fleet: str, sysid: int, neighbours: list[int]) -> Peer:
        peers.append(Peer(fleet, sysid, neighbours, router.endpoint))
        return peers[-1]

    yield make
    for p in peers:
        p.stop()
