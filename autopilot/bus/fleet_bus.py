"""The fleet bus: event-triggered neighbour states and membership over Zenoh (thin shell; the
only autopilot module that imports ``zenoh``; eclipse-zenoh pinned to 1.10.2 in pyproject).

Key expressions (one namespace per fleet; sysid = MAVLink system id = instance + 1):
    hexafleet/<fleet>/<sysid>/state   the vehicle's ``NeighbourState``, 72-byte payload of
                                      ``autopilot.bus.neighbour_message`` (float64, versioned)
    hexafleet/<fleet>/<sysid>/alive   its liveliness token: PUT while its session lives, DELETE
                                      when it closes or its process dies (the router sees the
                                      TCP link drop at once; a silent link after the lease)

Delivery rule (what makes lockstep and Zenoh agree; same config + seed => same run):
  1. Data published at tick k is used from tick k+1, never at tick k (the in-process runner
     does the same, so both shells compute the same numbers).
  2. Each vehicle publishes at most once per tick, when its broadcast trigger fires
     (``autopilot.control.broadcast_trigger``), with seq = its publication counter (1, 2, ...;
     0 = nothing published yet), and its lockstep answer for tick k states the seq it last
     published (``FleetBus.last_published_seq``).
  3. The simulator relays, with the state for tick k+1, every vehicle's announced seq.
  4. Before computing tick k+1 the vehicle calls ``wait_for({m: seq_m for in-neighbours m})``:
     it blocks (bounded in wall time) until it holds exactly the announced message of each
     neighbour. A fast neighbour may already have published its tick-(k+1) message, so the
     bus keeps a small ring per neighbour (``autopilot.bus.neighbour_inbox``) and returns the
     announced seq, not the newest. Arrival timing therefore never changes what is computed.
  A missing message is a loud ``NeighbourTimeout`` naming sysids and seqs (``NeighbourLost``
  if that neighbour's liveliness token went away) — never a silent fallback.

Session: client mode by default. Every vehicle opens one TCP link to the router at the explicit
connect endpoints; all traffic is routed there (star topology, one route per message, so each
sender's messages arrive in publication order). Peer mode (``mode="peer"``) is for vehicles
that exchange over direct links: each must listen (``listen_endpoints``; a peer that only
connects hears nothing — zenoh 1.10's router does not relay between peers), and gossip through
the router tells the peers each other's endpoints. Multicast scouting is off in both. The publisher is reliable with congestion
control BLOCK (a full queue delays the publisher instead of dropping — determinism) and not
express: zenoh's batcher sends at once when its queue is idle, so batching costs no latency
(bench_bus: same median round trip, lower p99) and gives ~3x the throughput of express.

Threads: zenoh calls the subscriber callbacks on its own threads; the inbox, counters and
membership are guarded by one lock, and ``wait_for`` sleeps on a condition of that lock.
"""
from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass
from types import TracebackType
from typing import Iterable, Mapping, NamedTuple, Sequence

import zenoh

from autopilot.control.vehicle_controller import NeighbourState
from autopilot.bus.neighbour_inbox import NeighbourInbox
from autopilot.bus.neighbour_message import NeighbourMessageError, decode, encode
from contracts.config_error import ConfigError

NAMESPACE = "hexafleet"
MODES = ("client", "peer")
LEASE_MS = 2000  # a vehicle whose link goes silent is declared gone after this [ms]
# Liveliness changes travel at zenoh's control priority, ahead of data still queued in the
# router, so a vehicle's last messages can arrive just after its DELETE: wait_for keeps waiting
# this long after a loss before it gives up on that neighbour [s].
LOST_GRACE_S = 0.2
_MAX_EVENTS = 1024


def state_key(fleet_name: str, sysid: int) -> str:
    """Key expression of vehicle ``sysid``'s neighbour-state publications."""
    return f"{NAMESPACE}/{fleet_name}/{sysid}/state"


def alive_key(fleet_name: str, sysid: int) -> str:
    """Key expression of vehicle ``sysid``'s liveliness token."""
    return f"{NAMESPACE}/{fleet_name}/{sysid}/alive"


class BusError(RuntimeError):
    """A fleet-bus failure (session, misuse, or missing neighbour data)."""


class NeighbourTimeout(BusError):
    """``wait_for`` did not get every announced message in time.

    missing: {sysid: announced seq} still not held; newest: {sysid: newest seq held}."""

    def __init__(self, message: str, missing: Mapping[int, int], newest: Mapping[int, int]) -> None:
        super().__init__(message)
        self.missing = dict(missing)
        self.newest = dict(newest)


class NeighbourLost(NeighbourTimeout):
    """A neighbour whose announced message is missing has lost its liveliness token."""


class MembershipEvent(NamedTuple):
    """kind: "joined" | "lost"; sysid: the in-neighbour concerned."""

    kind: str
    sysid: int


@dataclass(frozen=True, slots=True)
class BusCounters:
    """published: own messages sent; received: stored messages per in-neighbour sysid;
    gaps / out_of_order / duplicates: arrivals so classified by seq (duplicates dropped);
    malformed: payloads dropped because they did not decode or named another sender."""

    published: int
    received: dict[int, int]
    gaps: int
    out_of_order: int
    duplicates: int
    malformed: int


def _json_list(items: Sequence[str]) -> str:
    return "[" + ", ".join('"' + s.replace('"', "") + '"' for s in items) + "]"


def _check_fleet_name(name: str) -> str:
    if not name or any(c in name for c in "/*$?#"):
        raise ConfigError(f"fleet name {name!r}: must be non-empty without '/', '*', '$', '?', '#'")
    return name


class FleetBus:
    """One vehicle's connection to the fleet bus (context manager).

    fleet_name:          namespace segment ``<fleet>`` of every key
    sysid:               this vehicle's MAVLink system id (1..255)
    in_neighbour_sysids: the vehicles it receives from (a_im > 0)
    connect_endpoints:   router endpoints, e.g. ("tcp/127.0.0.1:7447",)
    listen_endpoints:    own endpoints (peer mode only)
    mode:                "client" (default) or "peer"
    ring_size:           messages kept per neighbour [-]
    connect_timeout_s:   how long to retry reaching a router that is not up yet [s]

    Raises ConfigError on bad arguments, or when another live session already holds this
    sysid's liveliness token (duplicate system id); BusError if no router can be reached.
    """

    def __init__(self, fleet_name: str, sysid: int, in_neighbour_sysids: Iterable[int],
                 connect_endpoints: Sequence[str], listen_endpoints: Sequence[str] = (), *,
                 mode: str = "client", ring_size: int = 8, connect_timeout_s: float = 5.0) -> None:
        self.fleet_name = _check_fleet_name(fleet_name)
        if not 1 <= sysid <= 255:
            raise ConfigError(f"fleet bus: sysid {sysid} outside 1..255")
        self.sysid = sysid
        neighbours = tuple(int(s) for s in in_neighbour_sysids)
        if sysid in neighbours or len(set(neighbours)) != len(neighbours) \
                or not all(1 <= s <= 255 for s in neighbours):
            raise ConfigError(f"fleet bus: in-neighbours of {sysid} must be distinct sysids in 1..255 "
                              f"other than its own, got {list(neighbours)}")
        self.in_neighbours = neighbours
        if mode not in MODES:
            raise ConfigError(f"fleet bus: mode must be one of {MODES}, got {mode!r}")
        if mode == "client" and listen_endpoints:
            raise ConfigError("fleet bus: listen endpoints need mode 'peer' (a client only connects)")
        if mode == "peer" and not listen_endpoints:
            raise ConfigError("fleet bus: mode 'peer' needs listen endpoints (peers exchange over "
                              "direct links; the router does not relay between them)")
        if not connect_endpoints:
            raise ConfigError("fleet bus: at least one connect endpoint (the router) is required")
        self.mode = mode

        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._inbox = NeighbourInbox(neighbours, ring_size)
        self._published = 0
        self._last_seq = 0
        self._malformed = 0
        self.last_malformed = ""  # reason of the last dropped payload (diagnostics)
        self._alive: set[int] = set()
        self._lost: dict[int, float] = {}  # sysid -> wall time of the loss (time.monotonic) [s]
        self._events: collections.deque[MembershipEvent] = collections.deque(maxlen=_MAX_EVENTS)
        self._closed = False

        conf = zenoh.Config()
        conf.insert_json5("mode", f'"{mode}"')
        conf.insert_json5("connect/endpoints", _json_list(connect_endpoints))
        conf.insert_json5("connect/timeout_ms", str(int(connect_timeout_s * 1000)))
        conf.insert_json5("connect/exit_on_failure", "true")
        conf.insert_json5("listen/endpoints", _json_list(listen_endpoints))
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("scouting/delay", "0")
        conf.insert_json5("transport/link/tx/lease", str(LEASE_MS))
        try:
            self._session = zenoh.open(conf)
        except zenoh.ZError as err:
            raise BusError(f"fleet bus {fleet_name}/{sysid}: cannot reach a router at "
                           f"{', '.join(connect_endpoints)}: {' '.join(str(err).split())}") from None
        try:
            self._declare()
        except BaseException:
            self._session.close()
            raise

    def _declare(self) -> None:
        s = self._session
        own_alive = alive_key(self.fleet_name, self.sysid)
        if any(r.ok is not None for r in s.liveliness().get(own_alive, timeout=2.0)):
            raise ConfigError(f"fleet bus {self.fleet_name}: sysid {self.sysid} is already on the bus "
                              "(duplicate system id)")
        self._publisher = s.declare_publisher(state_key(self.fleet_name, self.sysid),
                                              congestion_control=zenoh.CongestionControl.BLOCK,
                                              reliability=zenoh.Reliability.RELIABLE, express=False)
        self._subscribers = [s.declare_subscriber(state_key(self.fleet_name, m), self._receiver(m))
                             for m in self.in_neighbours]
        self._alive_sub = s.liveliness().declare_subscriber(f"{NAMESPACE}/{self.fleet_name}/*/alive",
                                                            self._on_liveliness, history=True)
        self._token = s.liveliness().declare_token(own_alive)

    # --- zenoh threads -------------------------------------------------------------------
    def _receiver(self, sender: int):
        def on_sample(sample: zenoh.Sample) -> None:
            reason = ""
            state = None
            if sample.kind != zenoh.SampleKind.PUT:
                reason = f"{sample.kind} on {sample.key_expr}"
            else:
                try:
                    state = decode(sample.payload.to_bytes())
                except NeighbourMessageError as err:
                    reason = f"from {sender}: {err}"
                if state is not None and state.sysid != sender:
                    reason = f"sysid {state.sysid} published on the key of {sender}"
            with self._cond:
                if reason:
                    self._malformed += 1
                    self.last_malformed = reason
                    return
                self._inbox.add(state)
                self._cond.notify_all()
        return on_sample

    def _on_liveliness(self, sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        try:
            sysid = int(parts[2])
        except (IndexError, ValueError):
            return  # a token under our namespace that is not a vehicle's: not ours to judge
        if sysid not in self.in_neighbours:
            return
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT and sysid not in self._alive:
                self._alive.add(sysid)
                self._lost.pop(sysid, None)
                self._events.append(MembershipEvent("joined", sysid))
            elif sample.kind == zenoh.SampleKind.DELETE and sysid in self._alive:
                self._alive.discard(sysid)
                self._lost[sysid] = time.monotonic()
                self._events.append(MembershipEvent("lost", sysid))
            self._cond.notify_all()

    # --- caller's thread -----------------------------------------------------------------
    @property
    def last_published_seq(self) -> int:
        """The seq of this vehicle's last publication (0: none yet) — what its lockstep answer
        announces."""
        with self._lock:
            return self._last_seq

    def publish(self, state: NeighbourState) -> None:
        """Publish this vehicle's state; ``state.sysid`` must be ours and ``state.seq`` the
        next counter value (last_published_seq + 1). Blocks, never drops, if the link is full."""
        if self._closed:
            raise BusError(f"fleet bus {self.fleet_name}/{self.sysid}: publish after close")
        if state.sysid != self.sysid:
            raise BusError(f"fleet bus: vehicle {self.sysid} cannot publish a state of sysid {state.sysid}")
        with self._lock:
            expected = self._last_seq + 1
        if state.seq != expected:
            raise BusError(f"fleet bus {self.sysid}: seq {state.seq} published, expected {expected}")
        payload = encode(state)
        self._publisher.put(payload)
        with self._lock:
            self._last_seq = state.seq
            self._published += 1

    def message_for(self, neighbour_sysid: int, seq: int) -> NeighbourState | None:
        """The held message of ``neighbour_sysid`` with exactly ``seq`` (None for seq 0 or if
        it is not held); never waits."""
        self._check_neighbour(neighbour_sysid)
        if seq == 0:
            return None
        with self._lock:
            return self._inbox.get(neighbour_sysid, seq)

    def latest(self, neighbour_sysid: int) -> NeighbourState | None:
        """The held message of ``neighbour_sysid`` with the highest seq (None if none)."""
        self._check_neighbour(neighbour_sysid)
        with self._lock:
            return self._inbox.latest(neighbour_sysid)

    def wait_for(self, required: Mapping[int, int], timeout_s: float) -> dict[int, NeighbourState | None]:
        """Block until each ``required[sysid] = seq`` message is held; seq 0 maps to None at once.

        Raises NeighbourTimeout naming the missing sysids and seqs when ``timeout_s`` wall
        seconds pass (or at once when a missing seq was already pushed out of the ring), and
        NeighbourLost when a neighbour with a missing message lost its liveliness token at
        least LOST_GRACE_S ago (in-flight data may trail the DELETE).
        """
        for m in required:
            self._check_neighbour(m)
        wanted = {m: s for m, s in required.items() if s != 0}
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                missing = {m: s for m, s in wanted.items() if self._inbox.get(m, s) is None}
                if not missing:
                    out: dict[int, NeighbourState | None] = {m: None for m in required}
                    out.update({m: self._inbox.get(m, s) for m, s in wanted.items()})
                    return out
                newest = {m: self._inbox.newest_seq(m) for m in missing}
                what = ", ".join(f"sysid {m} seq {s} (newest held {newest[m]})" for m, s in missing.items())
                evicted = [m for m, s in missing.items() if self._inbox.evicted(m, s)]
                if evicted:
                    raise NeighbourTimeout(f"fleet bus {self.sysid}: already evicted from the ring: {what}",
                                           missing, newest)
                now = time.monotonic()
                lost = sorted(m for m in missing if m in self._lost)
                settled = [m for m in lost if now - self._lost[m] >= LOST_GRACE_S]
                if settled:
                    raise NeighbourLost(f"fleet bus {self.sysid}: neighbour(s) {settled} lost liveliness; "
                                        f"missing {what}", missing, newest)
                left = deadline - now
                if left <= 0:
                    raise NeighbourTimeout(f"fleet bus {self.sysid}: no message within {timeout_s} s "
                                           f"from {what}", missing, newest)
                if lost:
                    left = min(left, max(1e-3, min(LOST_GRACE_S - (now - self._lost[m]) for m in lost)))
                self._cond.wait(left)

    def alive_neighbours(self) -> frozenset[int]:
        """In-neighbours whose liveliness token is currently present."""
        with self._lock:
            return frozenset(self._alive)

    def poll_events(self) -> list[MembershipEvent]:
        """Membership events since the last call, oldest first; never blocks."""
        with self._lock:
            out = list(self._events)
            self._events.clear()
        return out

    def counters(self) -> BusCounters:
        with self._lock:
            c = self._inbox.counters()
            return BusCounters(self._published, c.received, c.gaps, c.out_of_order, c.duplicates,
                               self._malformed)

    def _check_neighbour(self, sysid: int) -> None:
        if sysid not in self.in_neighbours:
            raise BusError(f"fleet bus {self.sysid}: {sysid} is not an in-neighbour "
                           f"(in-neighbours: {list(self.in_neighbours)})")

    def close(self) -> None:
        """Undeclare the token, subscribers and publisher, then close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for entity in (getattr(self, "_token", None), getattr(self, "_alive_sub", None),
                       *getattr(self, "_subscribers", ()), getattr(self, "_publisher", None)):
            if entity is not None:
                entity.undeclare()
        self._session.close()

    def __enter__(self) -> "FleetBus":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
