"""What a vehicle holds of its in-neighbours' broadcasts: a small ring per neighbour, in arrival
order, looked up by sequence number (pure; no locks, no I/O — ``FleetBus`` guards it).

Why a ring and not "the latest": under the delivery rule (see ``autopilot.bus.fleet_bus``) a
vehicle at tick k+1 needs exactly the message its neighbour announced for tick k, but a fast
neighbour may already have published its tick-(k+1) message. Under lockstep a neighbour is at
most one tick ahead, so a few entries suffice; the ring size is a parameter.

Each arrival is classified by its seq against the newest seq seen from that sender:
  "new"          seq = newest + 1 (or the first message)            stored
  "gap"          seq > newest + 1: some seqs were skipped            stored, counted
  "out_of_order" seq < newest and not held (late, or already evicted) stored, counted
  "duplicate"    seq already held                                   dropped, counted
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Iterable

from autopilot.control.vehicle_controller import NeighbourState

ARRIVALS = ("new", "gap", "out_of_order", "duplicate")


@dataclass(slots=True)
class _Ring:
    entries: deque[NeighbourState]
    newest_seq: int = 0
    received: int = 0


@dataclass(frozen=True, slots=True)
class InboxCounters:
    """received: stored messages per sender sysid; gaps / out_of_order / duplicates: arrivals so
    classified (all senders); duplicates are not stored."""

    received: dict[int, int] = field(default_factory=dict)
    gaps: int = 0
    out_of_order: int = 0
    duplicates: int = 0


class NeighbourInbox:
    """Per-sender rings of the last ``ring_size`` stored messages."""

    def __init__(self, sysids: Iterable[int], ring_size: int = 8) -> None:
        if ring_size < 2:
            raise ValueError(f"ring_size must be >= 2, got {ring_size}")
        self._rings = {int(s): _Ring(deque(maxlen=ring_size)) for s in sysids}
        self._counts = {k: 0 for k in ARRIVALS}

    @property
    def sysids(self) -> tuple[int, ...]:
        return tuple(self._rings)

    def add(self, state: NeighbourState) -> str:
        """Store ``state`` (from one of ``sysids``); returns its classification (module doc)."""
        ring = self._rings[state.sysid]
        if any(m.seq == state.seq for m in ring.entries):
            kind = "duplicate"
        elif ring.newest_seq == 0 or state.seq == ring.newest_seq + 1:
            kind = "new"
        elif state.seq > ring.newest_seq:
            kind = "gap"
        else:
            kind = "out_of_order"
        self._counts[kind] += 1
        if kind != "duplicate":
            ring.entries.append(state)
            ring.received += 1
            ring.newest_seq = max(ring.newest_seq, state.seq)
        return kind

    def get(self, sysid: int, seq: int) -> NeighbourState | None:
        """The held message of ``sysid`` with exactly ``seq``, else None."""
        for m in self._rings[sysid].entries:
            if m.seq == seq:
                return m
        return None

    def newest_seq(self, sysid: int) -> int:
        """Highest seq seen from ``sysid`` (0: nothing yet)."""
        return self._rings[sysid].newest_seq

    def latest(self, sysid: int) -> NeighbourState | None:
        """The held message with the highest seq, None if nothing is held."""
        entries = self._rings[sysid].entries
        return max(entries, key=lambda m: m.seq) if entries else None

    def evicted(self, sysid: int, seq: int) -> bool:
        """True when ``seq`` can no longer be returned: it is not held, the ring is full and
        every held seq is newer (it was pushed out, or it will only ever arrive too late)."""
        ring = self._rings[sysid]
        full = len(ring.entries) == ring.entries.maxlen
        return (full and self.get(sysid, seq) is None
                and all(m.seq > seq for m in ring.entries))

    def counters(self) -> InboxCounters:
        return InboxCounters({s: r.received for s, r in self._rings.items()}, self._counts["gap"],
                             self._counts["out_of_order"], self._counts["duplicate"])
