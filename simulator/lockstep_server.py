"""The lockstep server: one process, one thread, N TCP links, one sim clock (thin I/O shell).

Contract: contracts/LOCKSTEP.md. In short, for vehicle i (MAVLink system id i + 1) the server
listens on ``host:base_port + i``; once all N links are connected it runs, per exchange k
(every ``exchange_steps`` physics steps):

    write   send every active vehicle its tick bundle stamped t_k (state after noise, or with the
            raw feed the sensors sampled from the true state; with a battery, BATTERY_STATUS on
            tick 0 and every 100 ms of sim time)
    read    wait until every active vehicle answered HIL_ACTUATOR_CONTROLS(time_usec = t_k)
    compute advance all vehicles through exchange_steps physics steps to t_{k+1} with the (N, 6)
            actuator array held (zero-order hold)

Before a vehicle's first answer its tick-0 bundle is resent every ``freewheel_period_s`` (wall
time; sim time does not advance). Protocol anomalies are reported one line each on the log
stream and counted; vehicle faults (silent, closed, answers from the future, missing lockstep
flag, non-finite controls) raise ``LockstepError`` or, with ``on_fault="drop"``, remove the
vehicle from the barrier and hold its last command (logged loudly).

Pacing: ``speed`` None = as fast as possible; X > 0 paces sim time to X times wall time on one
world clock (the wall start is taken when tick 0 completes).
"""
from __future__ import annotations

import selectors
import socket
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, TextIO

import numpy as np

from contracts.config_error import ConfigError
from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome
from contracts.lockstep_codec import (ANNOUNCEMENT_FRAMES, BUS_RELAY_MAX_VEHICLES, BUS_SEQ_NAME, MSG_HEARTBEAT,
                                      MSG_HIL_ACTUATOR_CONTROLS, MSG_NAMED_VALUE_INT, N_ACTUATORS,
                                      ActuatorAnswer, announcement_frames, decode_actuators, decode_answer,
                                      decode_named_value_int, ned_wire_values)
from contracts.mavlink_frame import Frame, FrameError, FrameParser
from simulator.battery import FleetBattery
from simulator.battery_status import BatteryStatusFrames
from simulator.bundle_encoder import BundleEncoder, tick_bundle
from simulator.fleet_plant import FleetPlant
from simulator.lockstep_answers import AnswerTracker, Verdict
from simulator.raw_bundle_encoder import RawBundleEncoder
from simulator.sensors import SensorSuite

_RECV_BYTES = 65536


class LockstepError(RuntimeError):
    """A vehicle fault under the ``exit`` policy, or a startup timeout; one-line message."""


@dataclass(frozen=True)
class ServerConfig:
    """host/base_port: listen address, vehicle i on base_port + i.
    connect_timeout_s: wall bound for all N vehicles to connect, and for each to answer its
        first tick-0 state (autopilot start-up) [s].
    silent_timeout_s: wall bound for an answer once a vehicle has answered once [s].
    on_fault: "exit" (raise LockstepError) or "drop" (remove from barrier, hold last command).
    speed: None = as fast as possible, else sim time / wall time.
    duration_s: sim seconds to run (None = forever).
    freewheel_period_s: resend period of the tick-0 state before the first answer [s].
    exchange_steps: physics steps per lockstep exchange (the exchange period / the plant's dt);
        the plant integrates that many steps between two exchanges with the answers held.
    until_landed: also end after the first exchange whose answers are all disarmed once every
        vehicle has answered armed (a whole flight that landed: contracts/LOCKSTEP.md)."""

    host: str = "127.0.0.1"
    base_port: int = 4560
    connect_timeout_s: float = 60.0
    silent_timeout_s: float = 5.0
    on_fault: str = "exit"
    speed: float | None = None
    duration_s: float | None = None
    freewheel_period_s: float = 0.1
    exchange_steps: int = 1
    until_landed: bool = False


@dataclass(frozen=True)
class RunSummary:
    """wall_time_s: from the first tick-0 send to the end; startup_wall_s: the part of it until
    every vehicle had answered tick 0 (autopilot start-up, free-wheel)."""

    ticks: int
    sim_time_s: float
    wall_time_s: float
    anomalies: dict[str, int]
    dropped_sysids: tuple[int, ...]
    startup_wall_s: float = 0.0

    @property
    def real_time_factor(self) -> float:
        """Lockstep throughput after start-up: sim seconds of ticks 1.. per wall second."""
        wall = self.wall_time_s - self.startup_wall_s
        steady_sim = self.sim_time_s * (self.ticks - 1) / self.ticks if self.ticks > 1 else self.sim_time_s
        return steady_sim / wall if wall > 0 else float("inf")

    def line(self) -> str:
        anomalies = ", ".join(f"{k} {v}" for k, v in sorted(self.anomalies.items())) or "none"
        dropped = ",".join(map(str, self.dropped_sysids)) or "none"
        return (f"hexa-sim: done: {self.ticks} ticks, sim {self.sim_time_s:.3f} s, wall "
                f"{self.wall_time_s:.3f} s ({self.startup_wall_s:.3f} s until every vehicle answered tick 0), "
                f"real-time factor {self.real_time_factor:.2f} (after tick 0), "
                f"anomalies: {anomalies}, dropped sysids: {dropped}")


@dataclass
class _Link:
    index: int
    listener: socket.socket
    sock: socket.socket | None = None
    parser: FrameParser = field(default_factory=FrameParser)
    tracker: AnswerTracker | None = None
    seq_in: int | None = None
    waiting_since: float = 0.0  # wall time the current tick's state was sent
    last_send: float = 0.0
    connected_at: float = 0.0
    dropped: bool = False
    outbuf: bytearray = field(default_factory=bytearray)
    pending_bus_seq: int | None = None  # BUS_SEQ received, committed with the next accepted answer

    @property
    def sysid(self) -> int:
        return self.index + 1


class LockstepServer:
    """Lockstep master for an injected plant.

    plant:   FleetPlant (true state, time, actuator mode, dt)
    config:  ServerConfig
    measure: true state -> state sent to the autopilots (measurement noise); identity if None
    advance: (actuators (N, 6), armed (N,) bool) -> None, integrates one step (wind etc.);
             plant.step if None
    log:     stream for one-line reports (stderr by default)
    record:  called once per physics step with (step, truth, actuators): the truth at every
             step of the exchange and the answers held over it (the run record of
             ``hexa-sim --record``)
    battery: the fleet's packs (drawn by ``advance``), None: the plant has no battery; the
             announcement says which (BAT_PER_US) and the bundles carry BATTERY_STATUS
    sensors: the raw feed's sensor models (sampled once per exchange from the true state; the
             bundles are raw bundles, SENS_FEED 1, ``measure`` unused), None: the state feed
    home:    the W origin on the earth (the raw feed's latitudes and longitudes)
    advance_exchange: (actuators, armed, steps, stop) -> steps taken, the exchange's physics
             steps in one call instead of ``advance`` per step (``FleetSimulation.step_exchange``;
             ``stop`` sees the truth before each later step, for ``record``)
    """

    def __init__(self, plant: FleetPlant, config: ServerConfig,
                 measure: Callable[[FleetState], FleetState] | None = None,
                 advance: Callable[[np.ndarray], None] | None = None,
                 log: TextIO | None = None,
                 record: Callable[[int, FleetState, np.ndarray], None] | None = None,
                 battery: FleetBattery | None = None, sensors: SensorSuite | None = None,
                 home: GeoHome = GeoHome(), advance_exchange: Callable[..., int] | None = None) -> None:
        if config.on_fault not in ("exit", "drop"):
            raise ConfigError(f"on_fault: expected 'exit' or 'drop', got {config.on_fault!r}")
        if config.speed is not None and not config.speed > 0.0:
            raise ConfigError(f"speed: expected a positive factor, got {config.speed!r}")
        self.plant = plant
        self.cfg = config
        self.n = plant.n_vehicles
        if not (isinstance(config.exchange_steps, int) and config.exchange_steps >= 1):
            raise ConfigError(f"exchange_steps: expected a whole number of physics steps >= 1, "
                              f"got {config.exchange_steps!r}")
        self.dt_us = round(plant.dt_s * 1e6)
        self.exchange_us = self.dt_us * config.exchange_steps
        self._measure = measure
        self._advance = advance or (lambda actuators, armed: plant.step(actuators, None, armed))
        self._advance_exchange = advance_exchange
        self._log = log or sys.stderr
        self._sel = selectors.DefaultSelector()
        self._links: list[_Link] = []
        # each vehicle's last accepted controls and armed flag, as decoded (one array per exchange)
        self._controls: list[tuple[float, ...]] = [(0.0,) * N_ACTUATORS] * self.n
        self.anomalies: dict[str, int] = {}
        self.tick = 0
        self._tick_us = plant.time_us
        self._answered = [False] * self.n
        self._record = record
        self._armed = [True] * self.n  # from each answer's mode flag (SAFETY_ARMED)
        # bus relay: last published bus sequence number per vehicle (None until a vehicle uses it)
        self._bus_seqs: list[int] | None = None
        self._encoder = BundleEncoder(self.n)  # owns each link's outgoing frame sequence number
        self._battery_frames = BatteryStatusFrames(battery) if battery is not None else None
        self._battery_payloads: np.ndarray | None = None  # this tick's BATTERY_STATUS payloads, if due
        self._sensors = sensors
        self._raw_encoder = RawBundleEncoder(self.n, home) if sensors is not None else None
        # each link's outgoing frame sequence numbers, owned by the feed's encoder
        self._seqs = self._encoder.seqs if self._raw_encoder is None else self._raw_encoder.seqs

    # ------------------------------------------------------------------ setup

    @property
    def ports(self) -> list[int]:
        return [link.listener.getsockname()[1] for link in self._links]

    def listen(self) -> None:
        """Bind and listen on base_port + i for every vehicle; a busy port is a ConfigError."""
        for i in range(self.n):
            port = self.cfg.base_port + i
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((self.cfg.host, port))
            except OSError as err:
                s.close()
                self.close()
                raise ConfigError(f"--base-port: cannot listen on {self.cfg.host}:{port} for vehicle "
                                  f"sysid {i + 1} ({err.strerror})") from None
            s.listen(1)
            s.setblocking(False)
            self._links.append(_Link(index=i, listener=s))
            self._sel.register(s, selectors.EVENT_READ, ("listen", i))

    def close(self) -> None:
        for link in self._links:
            for s in (link.sock, link.listener):
                if s is not None:
                    try:
                        self._sel.unregister(s)
                    except (KeyError, ValueError):
                        pass
                    s.close()
            link.sock = None
        self._sel.close()

    # ------------------------------------------------------------------ reporting

    def _report(self, kind: str, link: _Link, detail: str) -> None:
        self.anomalies[kind] = self.anomalies.get(kind, 0) + 1
        t = self._tick_us * 1e-6
        print(f"hexa-sim: vehicle sysid {link.sysid} at tick {self.tick} (t={t:.6f} s): {kind}: {detail}",
              file=self._log, flush=True)

    def _fault(self, link: _Link, message: str) -> None:
        """Vehicle fault: raise (exit policy) or drop the vehicle and hold its last command."""
        if self.cfg.on_fault == "exit":
            raise LockstepError(message)
        self.anomalies["dropped"] = self.anomalies.get("dropped", 0) + 1
        held = ("its last command " + np.array2string(np.array(self._controls[link.index]), precision=4)
                if link.tracker and link.tracker.answered_once else "zeros (it never answered)")
        print(f"hexa-sim: {message}; DROPPED from the lockstep, holding {held} for the rest of the run",
              file=self._log, flush=True)
        link.dropped = True
        self._answered[link.index] = True
        if all(lk.dropped for lk in self._links):
            raise LockstepError("every vehicle has been dropped; nothing left to simulate")
        if link.sock is not None:
            self._sel.unregister(link.sock)
            link.sock.close()
            link.sock = None

    # ------------------------------------------------------------------ I/O helpers

    def _send(self, link: _Link, data: bytes) -> None:
        if link.sock is None:
            return
        if not link.outbuf:
            try:
                sent = link.sock.send(data)
            except BlockingIOError:
                sent = 0
            except OSError as err:
                self._closed(link, f"send failed ({err.strerror})")
                return
            data = data[sent:]
            if not data:
                return
            self._sel.modify(link.sock, selectors.EVENT_READ | selectors.EVENT_WRITE, ("link", link.index))
        link.outbuf += data

    def _flush(self, link: _Link) -> None:
        try:
            sent = link.sock.send(link.outbuf)
        except BlockingIOError:
            return
        except OSError as err:
            self._closed(link, f"send failed ({err.strerror})")
            return
        del link.outbuf[:sent]
        if not link.outbuf:
            self._sel.modify(link.sock, selectors.EVENT_READ, ("link", link.index))

    def _closed(self, link: _Link, why: str) -> None:
        t = self._tick_us * 1e-6
        self._fault(link, f"vehicle sysid {link.sysid} closed the connection at tick {self.tick} "
                          f"(t={t:.6f} s): {why}")

    def _accept(self, i: int) -> None:
        link = self._links[i]
        conn, peer = link.listener.accept()
        if link.sock is not None or link.dropped:
            conn.close()
            self._report("refused extra connection", link, f"from {peer[0]}:{peer[1]}, already connected")
            return
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(False)
        link.sock = conn
        link.connected_at = time.monotonic()
        self._sel.register(conn, selectors.EVENT_READ, ("link", i))
        self._send(link, announcement_frames(link.sysid, self.plant.actuator_mode, self.dt_us, self.exchange_us,
                                             self.n, battery=self._battery_frames is not None,
                                             sensor_feed="state" if self._sensors is None else "raw"))
        self._seqs[i] = ANNOUNCEMENT_FRAMES

    def _receive(self, link: _Link) -> None:
        try:
            data = link.sock.recv(_RECV_BYTES)
        except BlockingIOError:
            return
        except OSError as err:
            self._closed(link, err.strerror or "recv failed")
            return
        if not data:
            self._closed(link, "EOF")
            return
        if not link.parser.buffered and self._fast_answer(link, data):
            return
        for item in link.parser.feed(data):
            if link.dropped:
                return
            if isinstance(item, FrameError):
                self._report("malformed frame", link, item.reason)
            else:
                self._on_frame(link, item)

    def _fast_answer(self, link: _Link, data: bytes) -> bool:
        """The steady state in one step: ``data`` is exactly this vehicle's next [BUS_SEQ] +
        answer with nothing to report about the framing. Returns False, having changed
        nothing, for anything else (the generic path then parses and reports it)."""
        fast = decode_answer(data)
        if fast is None:
            return False
        sysid, last_seq, bus_seq, answer = fast
        first_seq = (last_seq - (0 if bus_seq is None else 1)) & 0xFF
        if sysid != link.sysid or (link.seq_in is not None and first_seq != (link.seq_in + 1) & 0xFF):
            return False
        if bus_seq is not None and (self.n > BUS_RELAY_MAX_VEHICLES or not self._bus_seq_ok(link, bus_seq)):
            return False
        link.seq_in = last_seq
        if bus_seq is not None:
            link.pending_bus_seq = bus_seq
        self._on_answer(link, answer)
        return True

    def _bus_seq_ok(self, link: _Link, value: int) -> bool:
        """A vehicle's announced bus sequence number never goes back (delivery rule)."""
        return value >= 0 and (self._bus_seqs is None or value >= self._bus_seqs[link.index])

    def _on_frame(self, link: _Link, frame: Frame) -> None:
        if link.seq_in is not None and frame.seq != (link.seq_in + 1) & 0xFF:
            self._report("sequence gap", link, f"seq {frame.seq} after {link.seq_in}")
        link.seq_in = frame.seq
        if frame.sysid != link.sysid:
            self._fault(link, f"vehicle on port {self.cfg.base_port + link.index} sent system id "
                              f"{frame.sysid}, expected {link.sysid}")
            return
        if frame.msg_id == MSG_HIL_ACTUATOR_CONTROLS:
            self._on_answer(link, decode_actuators(frame))
        elif frame.msg_id == MSG_NAMED_VALUE_INT:
            name, value = decode_named_value_int(frame)
            if name != BUS_SEQ_NAME:
                self._report("unexpected message", link, f"NAMED_VALUE_INT {name!r} ignored")
            elif self.n > BUS_RELAY_MAX_VEHICLES:
                self._fault(link, f"the neighbour-bus relay carries at most {BUS_RELAY_MAX_VEHICLES} "
                                  f"vehicles, this fleet has {self.n}")
            elif not self._bus_seq_ok(link, value):
                self._report("bus sequence went back", link, f"BUS_SEQ {value} ignored")
            else:
                link.pending_bus_seq = value
        elif frame.msg_id != MSG_HEARTBEAT:
            self._report("unexpected message", link, f"message id {frame.msg_id} ignored")

    def _on_answer(self, link: _Link, answer: ActuatorAnswer) -> None:
        if link.tracker is None:  # before tick 0 was sent
            self._report("answer before any state", link, "ignored")
            return
        verdict = link.tracker.classify(answer, self._tick_us)
        if verdict is Verdict.ACCEPT:
            self._controls[link.index] = answer.controls
            self._armed[link.index] = answer.armed
            self._answered[link.index] = True
            if link.pending_bus_seq is not None:
                if self._bus_seqs is None:
                    self._bus_seqs = [0] * self.n
                self._bus_seqs[link.index] = link.pending_bus_seq
                link.pending_bus_seq = None
        elif verdict is Verdict.ECHO:
            self.anomalies["free-wheel echo"] = self.anomalies.get("free-wheel echo", 0) + 1
        elif verdict.is_fault:
            self._fault(link, f"vehicle sysid {link.sysid} at tick {self.tick} (t={self._tick_us * 1e-6:.6f} s): "
                              f"{verdict.value} (time_usec={answer.time_us}, flags={answer.flags}, "
                              f"controls={answer.controls})")
        else:
            self._report(verdict.value, link, f"time_usec={answer.time_us}, expected {self._tick_us}")

    def _poll(self, timeout: float) -> None:
        for key, mask in self._sel.select(timeout):
            kind, i = key.data
            link = self._links[i]
            if kind == "listen":
                self._accept(i)
                continue
            if link.sock is None:
                continue
            if mask & selectors.EVENT_WRITE and link.outbuf:
                self._flush(link)
            if mask & selectors.EVENT_READ and link.sock is not None:
                self._receive(link)

    # ------------------------------------------------------------------ phases

    def wait_for_connections(self) -> None:
        """Block (bounded by connect_timeout_s) until every vehicle is connected."""
        deadline = time.monotonic() + self.cfg.connect_timeout_s
        while True:
            missing = [link.sysid for link in self._links if link.sock is None and not link.dropped]
            if not missing:
                return
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                ports = ", ".join(str(self.cfg.base_port + s - 1) for s in missing)
                raise LockstepError(f"vehicles sysid {', '.join(map(str, missing))} did not connect within "
                                    f"{self.cfg.connect_timeout_s} s (ports {ports} on {self.cfg.host})")
            self._poll(remaining)

    def _send_tick(self, state: FleetState) -> None:
        """Every bundle is encoded first (one kernel call), then sent in one burst."""
        out, lens = self._encoder.encode(state, ned_wire_values(state), self._bus_seqs, self._battery_payloads)
        now = time.monotonic()
        for link in self._links:
            if link.dropped:
                continue
            self._send(link, out[link.index, :lens[link.index]].tobytes())
            link.waiting_since = now
            link.last_send = now

    def _send_raw_tick(self, truth: FleetState) -> None:
        """The raw feed's bundles of the true state ``truth``: the sensors sampled (once per
        exchange), every bundle encoded, then sent in one burst."""
        imu, fixes = self._sensors.sample(truth)
        bundles = self._raw_encoder.encode(truth, imu, fixes, self._sensors.specific_force_frd_mps2,
                                           self._bus_seqs, self._battery_payloads)
        now = time.monotonic()
        for link in self._links:
            if link.dropped:
                continue
            self._send(link, bundles[link.index])
            link.waiting_since = now
            link.last_send = now

    def _send_tick_to(self, link: _Link, state: FleetState) -> None:
        """Vehicle ``link``'s bundle of ``state`` again (free-wheel at tick 0: no relay yet; the
        raw feed resends the payloads of the exchange's one sensor sample)."""
        if self._raw_encoder is not None:
            self._send(link, self._raw_encoder.resend(link.index))
            return
        data, self._encoder.seqs[link.index] = tick_bundle(state, ned_wire_values(state), link.index,
                                                           int(self._encoder.seqs[link.index]),
                                                           battery=self._battery_payloads)
        self._send(link, data)

    def _await_answers(self, state: FleetState, first: bool) -> None:
        """The barrier: return when every active vehicle answered the current tick.

        Fast path: block in select until the earliest timer (silent bound or free-wheel
        resend); the per-vehicle timer scan runs only when that timer is due."""
        free_wheel = self.cfg.freewheel_period_s
        next_check = 0.0
        while not all(self._answered):
            now = time.monotonic()
            if now >= next_check:
                next_check = now + 1.0
                for link in self._links:
                    if self._answered[link.index]:
                        continue
                    before_first = not link.tracker.answered_once
                    bound = self.cfg.connect_timeout_s if before_first else self.cfg.silent_timeout_s
                    start = link.connected_at if before_first else link.waiting_since
                    if now - start >= bound:
                        self._fault(link, f"vehicle sysid {link.sysid} silent at tick {self.tick} "
                                          f"(t={self._tick_us * 1e-6:.6f} s) for {bound:.1f} s")
                        continue
                    next_check = min(next_check, start + bound)
                    if first and before_first:
                        if now - link.last_send >= free_wheel:  # free-wheel: resend the tick-0 state
                            self._send_tick_to(link, state)
                            link.tracker.t0_sent += 1
                            link.last_send = now
                        next_check = min(next_check, link.last_send + free_wheel)
                if all(self._answered):
                    return
            self._poll(max(0.0, next_check - now))

    def _pace(self, wall0: float, start_us: int) -> None:
        """Hold the next tick until wall0 + (t - t0) / speed, servicing sockets meanwhile."""
        target = wall0 + (self._tick_us - start_us) * 1e-6 / self.cfg.speed
        while (remaining := target - time.monotonic()) > 0:
            self._poll(remaining)

    def run(self) -> RunSummary:
        """Connect, then lockstep until duration_s sim seconds (or forever). Closes on exit."""
        try:
            self.wait_for_connections()
            start_us = self._tick_us = self.plant.time_us
            for link in self._links:
                link.tracker = AnswerTracker(t0_us=start_us, t0_sent=1)
            n_ticks = None if self.cfg.duration_s is None else round(self.cfg.duration_s * 1e6 / self.exchange_us)
            steps = self.cfg.exchange_steps
            ever_armed = np.zeros(self.n, dtype=bool)
            wall_start = time.monotonic()
            wall0 = wall_start
            pending: list = []  # exchange k's records, written once exchange k+1 is on its way
            try:
                while n_ticks is None or self.tick < n_ticks:
                    # write: the state at t_k (after measurement noise: one draw per exchange)
                    truth = self.plant.true_state()
                    raw = self._sensors is not None
                    state = truth if raw or not self._measure else self._measure(truth)
                    if self._battery_frames is not None:
                        self._battery_payloads = self._battery_frames.at_exchange(self._tick_us)
                    self._answered = [link.dropped for link in self._links]
                    if raw:  # the raw feed: the sensors of the true state (contracts/LOCKSTEP.md)
                        self._send_raw_tick(truth)
                    else:
                        self._send_tick(state)
                    for rec in pending:  # the vehicles compute meanwhile
                        self._record(*rec)
                    pending = []
                    # read: the fleet-wide barrier
                    self._await_answers(state, first=self.tick == 0)
                    if self.tick == 0:
                        wall0 = time.monotonic()
                        print(f"hexa-sim: flying: every vehicle answered tick 0, {wall0 - wall_start:.3f} s after "
                              f"the last one connected", file=self._log, flush=True)
                    # compute: integrate every vehicle through the exchange, answers held
                    actuators, armed = np.array(self._controls), np.array(self._armed)
                    first = self.tick * steps
                    if self._advance_exchange is not None:
                        stop = None
                        if self._record is not None:
                            pending.append((first, truth, actuators))
                            stop = lambda j, t: pending.append((first + j, t, actuators))  # noqa: E731 (None: go on)
                        self._advance_exchange(actuators, armed, steps, stop)
                    else:
                        for j in range(steps):
                            if self._record is not None:
                                pending.append((first + j, truth if j == 0 else self.plant.true_state(), actuators))
                            self._advance(actuators, armed)
                    expect = self._tick_us + self.exchange_us
                    if self.plant.time_us != expect:
                        raise RuntimeError(f"plant time {self.plant.time_us} us after an exchange, "
                                           f"expected {expect} us")
                    self._tick_us = expect
                    self.tick += 1
                    if self.cfg.speed is not None:
                        self._pace(wall0, start_us)
                    if self.cfg.until_landed:
                        ever_armed |= armed
                        if ever_armed.all() and not armed.any():
                            break
            finally:
                for rec in pending:
                    self._record(*rec)
            end = time.monotonic()
            return RunSummary(self.tick, (self._tick_us - start_us) * 1e-6, end - wall_start, dict(self.anomalies),
                              tuple(link.sysid for link in self._links if link.dropped),
                              startup_wall_s=(wall0 - wall_start) if self.tick > 0 else end - wall_start)
        finally:
            self.close()
