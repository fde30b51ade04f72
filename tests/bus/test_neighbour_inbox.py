"""NeighbourInbox (pure): classification of arrivals by seq, exact-seq lookup, ring eviction."""
from __future__ import annotations

import pytest

from autopilot.control.vehicle_controller import NeighbourState
from autopilot.bus.neighbour_inbox import NeighbourInbox


def msg(sysid: int, seq: int, tag: float = 0.0) -> NeighbourState:
    return NeighbourState(sysid, seq, 1000 * seq, (seq + tag, 0.0, 0.0), (0.0, 0.0, tag))


def test_in_order_arrivals_are_new_and_exact_seq_is_returned_not_the_newest():
    box = NeighbourInbox([2, 3], ring_size=4)
    for s in (1, 2, 3):
        assert box.add(msg(2, s)) == "new"
    assert box.get(2, 2) == msg(2, 2)          # the announced one, although 3 is newer
    assert box.latest(2) == msg(2, 3)
    assert box.get(3, 1) is None and box.latest(3) is None and box.newest_seq(3) == 0
    c = box.counters()
    assert c.received == {2: 3, 3: 0} and (c.gaps, c.out_of_order, c.duplicates) == (0, 0, 0)


def test_gap_out_of_order_and_duplicate_are_classified_and_counted():
    box = NeighbourInbox([5])
    assert box.add(msg(5, 1)) == "new"
    assert box.add(msg(5, 4)) == "gap"
    assert box.add(msg(5, 2)) == "out_of_order"
    assert box.add(msg(5, 2, tag=9.0)) == "duplicate"   # dropped: the first copy stays
    assert box.add(msg(5, 5)) == "new"
    assert box.get(5, 2) == msg(5, 2) and box.newest_seq(5) == 5
    c = box.counters()
    assert c.received == {5: 4} and (c.gaps, c.out_of_order, c.duplicates) == (1, 1, 1)


def test_ring_keeps_the_last_ring_size_messages_and_reports_eviction():
    box = NeighbourInbox([2], ring_size=3)
    for s in range(1, 7):
        box.add(msg(2, s))
    assert [box.get(2, s) is not None for s in range(1, 7)] == [False, False, False, True, True, True]
    assert box.evicted(2, 3) and box.evicted(2, 1)
    assert not box.evicted(2, 4)        # held
    assert not box.evicted(2, 7)        # not yet arrived: may still come


def test_not_full_ring_never_reports_eviction():
    box = NeighbourInbox([2], ring_size=4)
    box.add(msg(2, 5))                    # first message after a start-up gap
    assert not box.evicted(2, 3)


def test_ring_size_below_two_is_refused():
    with pytest.raises(ValueError, match="ring_size"):
        NeighbourInbox([1], ring_size=1)
