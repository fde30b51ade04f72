"""FleetBus over real zenoh: a router subprocess (module fixture) on a free loopback port,
peers in separate processes (bus_peer.py) or separate sessions; multicast scouting off."""
from __future__ import annotations

import math
import os
import signal
import struct
import time

import numpy as np
import pytest
import zenoh

from autopilot.control.vehicle_controller import NeighbourState
from autopilot.bus.fleet_bus import (LOST_GRACE_S, BusError, FleetBus, MembershipEvent, NeighbourLost, NeighbourTimeout,
                                 alive_key, state_key)
from bus_harness import wait_until
from bus_peer import burst_values
from contracts.config_error import ConfigError
from fleet.ports import free_base_port


def hexes(values) -> str:
    return " ".join(float.hex(float(v)) for v in values)


def raw_session(endpoint: str) -> zenoh.Session:
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", f'["{endpoint}"]')
    c.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(c)


def wait_joined(bus: FleetBus, sysids: set[int]) -> None:
    wait_until(lambda: bus.alive_neighbours() >= sysids, 10.0, f"liveliness of {sysids}")


def test_payloads_cross_processes_bit_exact(router, spawn, fleet):
    rng = np.random.default_rng(3)
    with FleetBus(fleet, 1, [2, 3], [router.endpoint]) as bus:
        p2, p3 = spawn(fleet, 2, [1]), spawn(fleet, 3, [])
        wait_joined(bus, {2, 3})
        sent = {}
        for sysid, peer in ((2, p2), (3, p3)):
            vals = rng.normal(scale=1e-3, size=6).tolist()
            vals[sysid] = -0.0 if sysid == 2 else 5e-324
            sent[sysid] = vals
            assert peer.cmd(f"pub 1 {123_456 + sysid} {hexes(vals)}") == {"ok": True}
        got = bus.wait_for({2: 1, 3: 1}, 5.0)
        for sysid, vals in sent.items():
            st = got[sysid]
            assert (st.sysid, st.seq, st.time_us) == (sysid, 1, 123_456 + sysid)
            assert [struct.pack("<d", v) for v in (*st.error_rad, *st.angle_rad)] == \
                   [struct.pack("<d", v) for v in vals]
        # and the other direction: vehicle 2 receives what this session publishes
        mine = (0.1, -0.2, math.pi / 3), (1e-12, 2.5, -7.0)
        bus.publish(NeighbourState(1, 1, 999, *mine))
        ans = p2.cmd("wait 1 1 5")
        assert ans["state"][:3] == [1, 1, 999]
        assert [float.fromhex(h) for h in ans["state"][3]] == [*mine[0], *mine[1]]
        c = bus.counters()
        assert c.published == 1 and c.received == {2: 1, 3: 1} and c.malformed == 0


def test_fast_publisher_exact_seq_is_selected_from_the_ring(router, spawn, fleet):
    with FleetBus(fleet, 1, [2], [router.endpoint], ring_size=8) as bus:
        p2 = spawn(fleet, 2, [])
        wait_joined(bus, {2})
        assert p2.cmd("burst 6") == {"ok": True}          # seqs 1..6 already sent
        wait_until(lambda: bus.latest(2) is not None and bus.latest(2).seq == 6, 5.0, "seq 6")
        for seq in (3, 1, 6, 4):
            e, a = burst_values(seq)
            assert bus.wait_for({2: seq}, 1.0)[2] == NeighbourState(2, seq, seq * 1000, e, a)
            assert bus.message_for(2, seq) == NeighbourState(2, seq, seq * 1000, e, a)
        # ring of 8: after 20 messages, seq 3 is gone -> loud at once, not after the timeout
        assert p2.cmd("burst 14") == {"ok": True}
        wait_until(lambda: bus.latest(2).seq == 20, 5.0, "seq 20")
        t0 = time.monotonic()
        with pytest.raises(NeighbourTimeout, match="evicted.*sysid 2 seq 3 \\(newest held 20\\)"):
            bus.wait_for({2: 3}, 5.0)
        assert time.monotonic() - t0 < 0.5
        c = bus.counters()
        assert c.received == {2: 20} and (c.gaps, c.out_of_order, c.duplicates) == (0, 0, 0)


def test_seq_zero_means_nothing_yet_and_never_waits(router, fleet):
    with FleetBus(fleet, 1, [2, 3], [router.endpoint]) as bus:
        t0 = time.monotonic()
        assert bus.message_for(2, 0) is None
        assert bus.wait_for({2: 0, 3: 0}, 10.0) == {2: None, 3: None}
        assert time.monotonic() - t0 < 0.1
        with pytest.raises(BusError, match="4 is not an in-neighbour"):
            bus.wait_for({4: 1}, 0.1)


def test_wait_for_timeout_names_the_missing_neighbour_and_seq(router, spawn, fleet):
    with FleetBus(fleet, 1, [2, 3], [router.endpoint]) as bus:
        p2 = spawn(fleet, 2, [])
        spawn(fleet, 3, [])
        wait_joined(bus, {2, 3})
        p2.cmd("burst 2")
        t0 = time.monotonic()
        with pytest.raises(NeighbourTimeout) as info:
            bus.wait_for({2: 2, 3: 1}, 0.3)
        waited = time.monotonic() - t0
        assert not isinstance(info.value, NeighbourLost)
        assert info.value.missing == {3: 1} and info.value.newest == {3: 0}
        assert "sysid 3 seq 1 (newest held 0)" in str(info.value) and "sysid 2" not in str(info.value)
        assert 0.3 <= waited < 1.5


def test_wait_for_wakes_when_the_message_arrives(router, spawn, fleet):
    """wait_for blocks on the condition, not on its timeout: it returns soon after arrival."""
    with FleetBus(fleet, 1, [2], [router.endpoint]) as bus:
        p2 = spawn(fleet, 2, [])
        wait_joined(bus, {2})
        p2.proc.stdin.write("burst 1\n")
        p2.proc.stdin.flush()
        t0 = time.monotonic()
        st = bus.wait_for({2: 1}, 10.0)[2]
        assert st.seq == 1 and time.monotonic() - t0 < 2.0
        assert p2.read() == {"ok": True}


def test_sigkill_shows_as_lost_within_seconds_and_join_as_joined(router, spawn, fleet):
    with FleetBus(fleet, 1, [2, 3], [router.endpoint]) as bus:
        assert bus.poll_events() == [] and bus.alive_neighbours() == frozenset()
        p2 = spawn(fleet, 2, [])
        wait_until(lambda: 2 in bus.alive_neighbours(), 10.0, "2 joined")
        assert bus.poll_events() == [MembershipEvent("joined", 2)]
        assert bus.poll_events() == []                     # drained, non-blocking
        p2.cmd("burst 1")
        assert bus.wait_for({2: 1}, 5.0)[2].seq == 1   # arrived before the crash (else the kill races it)
        os.kill(p2.proc.pid, signal.SIGKILL)
        t0 = time.monotonic()
        lost_after = wait_until(lambda: 2 not in bus.alive_neighbours(), 5.0, "2 lost")
        assert lost_after < 3.0
        assert bus.poll_events() == [("lost", 2)]
        # data that arrived before the crash is still served; what it never sent fails fast
        assert bus.wait_for({2: 1}, 1.0)[2].seq == 1
        t_call = time.monotonic()
        with pytest.raises(NeighbourLost, match=r"neighbour\(s\) \[2\] lost liveliness") as info:
            bus.wait_for({2: 2}, 5.0)
        # not before the grace for trailing in-flight data, and far before the 5 s timeout
        assert LOST_GRACE_S - 0.02 <= time.monotonic() - t_call < LOST_GRACE_S + 0.5
        assert info.value.missing == {2: 2} and info.value.newest == {2: 1}
        assert time.monotonic() - t0 < 4.0
        # a replacement vehicle 2 joins again
        spawn(fleet, 2, [])
        wait_until(lambda: 2 in bus.alive_neighbours(), 10.0, "2 re-joined")
        assert bus.poll_events() == [("joined", 2)]


def test_history_reports_neighbours_already_present_and_ignores_others(router, spawn, fleet):
    spawn(fleet, 2, [])
    spawn(fleet, 5, [])                                    # not an in-neighbour of 1
    spawn("other_" + fleet, 3, [])                         # another fleet on the same router
    with FleetBus(fleet, 1, [2, 3], [router.endpoint]) as bus:
        wait_until(lambda: 2 in bus.alive_neighbours(), 10.0, "history of 2")
        time.sleep(0.2)                                    # a window in which 3 and 5 must not appear
        assert bus.alive_neighbours() == {2}
        assert bus.poll_events() == [("joined", 2)]


def test_many_messages_arrive_all_in_order(router, spawn, fleet):
    """Reliable + BLOCK: a 3000-message burst loses nothing and keeps order."""
    with FleetBus(fleet, 1, [2], [router.endpoint]) as bus:
        p2 = spawn(fleet, 2, [])
        wait_joined(bus, {2})
        assert p2.cmd("burst 3000", timeout_s=20) == {"ok": True}
        e, a = burst_values(3000)
        assert bus.wait_for({2: 3000}, 10.0)[2] == NeighbourState(2, 3000, 3_000_000, e, a)
        c = bus.counters()
        assert c.received == {2: 3000} and (c.gaps, c.out_of_order, c.duplicates, c.malformed) == (0, 0, 0, 0)
        assert p2.cmd("counters")["published"] == 3000


def test_raw_publisher_duplicates_disorder_and_malformed_payloads_are_counted(router, fleet):
    from autopilot.bus.neighbour_message import encode
    raw = raw_session(router.endpoint)
    try:
        with FleetBus(fleet, 1, [2], [router.endpoint]) as bus:
            key = state_key(fleet, 2)
            good = [encode(NeighbourState(2, s, s, (0.0, 0.0, 0.0), (0.0, 0.0, float(s)))) for s in range(1, 6)]
            for payload in (good[0], good[0], good[3], good[1], b"\x00" * 10, good[4][:-1],
                            encode(NeighbourState(7, 9, 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))),
                            good[2][:40] + struct.pack("<d", math.nan) + good[2][48:], good[4]):
                raw.put(key, payload)
            wait_until(lambda: bus.counters().received[2] == 4 and bus.counters().malformed == 4, 5.0,
                       "all raw puts")
            c = bus.counters()
            # seq arrivals 1, 1(dup), 4(gap), 2(late), 5(new) ; 4 malformed
            assert (c.duplicates, c.gaps, c.out_of_order, c.malformed) == (1, 1, 1, 4)
            assert bus.message_for(2, 3) is None and bus.message_for(2, 2).angle_rad == (0.0, 0.0, 2.0)
            assert "not finite" in bus.last_malformed
    finally:
        raw.close()


def test_publish_enforces_own_sysid_and_consecutive_seq(router, fleet):
    with FleetBus(fleet, 1, [], [router.endpoint]) as bus:
        z = (0.0, 0.0, 0.0)
        with pytest.raises(BusError, match="seq 2 published, expected 1"):
            bus.publish(NeighbourState(1, 2, 0, z, z))
        with pytest.raises(BusError, match="cannot publish a state of sysid 4"):
            bus.publish(NeighbourState(4, 1, 0, z, z))
        bus.publish(NeighbourState(1, 1, 0, z, z))
        assert bus.last_published_seq == 1 and bus.counters().published == 1
    with pytest.raises(BusError, match="after close"):
        bus.publish(NeighbourState(1, 2, 0, z, z))


def test_duplicate_sysid_is_refused(router, spawn, fleet):
    spawn(fleet, 2, [])
    with pytest.raises(ConfigError, match="sysid 2 is already on the bus"):
        FleetBus(fleet, 2, [], [router.endpoint])


@pytest.mark.parametrize("kwargs, needle", [
    (dict(fleet_name="a/b"), "fleet name 'a/b'"),
    (dict(sysid=0), "sysid 0 outside"),
    (dict(in_neighbour_sysids=[1]), "in-neighbours of 1"),
    (dict(listen_endpoints=["tcp/127.0.0.1:0"]), "need mode 'peer'"),
    (dict(connect_endpoints=[]), "at least one connect endpoint"),
    (dict(mode="peer"), "mode 'peer' needs listen endpoints"),
    (dict(mode="router"), "mode must be one of"),
])
def test_bad_arguments_raise_config_error(kwargs, needle):
    args = dict(fleet_name="f", sysid=1, in_neighbour_sysids=[2], connect_endpoints=["tcp/127.0.0.1:1"])
    args.update(kwargs)
    with pytest.raises(ConfigError, match=needle):
        FleetBus(**args)


def test_no_router_is_a_bounded_bus_error():
    port = free_base_port(1)
    t0 = time.monotonic()
    with pytest.raises(BusError, match=f"cannot reach a router at tcp/127.0.0.1:{port}"):
        FleetBus("f", 1, [], [f"tcp/127.0.0.1:{port}"], connect_timeout_s=0.3)
    assert time.monotonic() - t0 < 3.0


def test_peer_mode_sessions_find_each_other_through_the_router(router, fleet):
    base = free_base_port(2)
    with FleetBus(fleet, 1, [2], [router.endpoint], [f"tcp/127.0.0.1:{base}"], mode="peer") as a, \
            FleetBus(fleet, 2, [1], [router.endpoint], [f"tcp/127.0.0.1:{base + 1}"], mode="peer") as b:
        wait_joined(a, {2})
        b.publish(NeighbourState(2, 1, 5, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0)))
        assert a.wait_for({2: 1}, 5.0)[2] == NeighbourState(2, 1, 5, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))


def test_close_undeclares_stops_callbacks_and_leaks_no_threads(router, fleet):
    def threads() -> int:
        return len(os.listdir("/proc/self/task"))

    FleetBus(fleet, 9, [], [router.endpoint]).close()     # warm up zenoh's shared runtime
    before = threads()
    watcher = FleetBus(fleet, 1, [2], [router.endpoint])
    try:
        for _ in range(3):
            bus = FleetBus(fleet, 2, [1], [router.endpoint])
            wait_joined(watcher, {2})
            bus.publish(NeighbourState(2, 1, 0, (0.0,) * 3, (0.0,) * 3))
            bus.close()
            bus.close()                                    # idempotent
            wait_until(lambda: 2 not in watcher.alive_neighbours(), 5.0, "token undeclared on close")
        watcher.close()
        assert [e.kind for e in watcher.poll_events()] == ["joined", "lost"] * 3
        received = watcher.counters().received[2]
        raw = raw_session(router.endpoint)
        try:
            from autopilot.bus.neighbour_message import encode
            raw.put(state_key(fleet, 2), encode(NeighbourState(2, 2, 0, (0.0,) * 3, (0.0,) * 3)))
            raw.liveliness().declare_token(alive_key(fleet, 2))
            time.sleep(0.2)                                # a window in which the closed bus must hear nothing
        finally:
            raw.close()
        assert watcher.counters().received[2] == received and watcher.poll_events() == []
    finally:
        watcher.close()
    wait_until(lambda: threads() <= before, 5.0, f"thread count back to {before}")
