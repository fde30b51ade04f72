"""The vehicle's MAVLink ground link: a UDP shell on wall time around the sans-I/O machines of
``autopilot/ground`` (contract: autopilot/GROUND_LINK.md).

Threads: ``GroundLink`` runs its own thread (select on two UDP sockets, timers on wall time),
so it answers while the lockstep is slow or paused. It never touches the controller: it reads
the ``snapshot`` the flight loop publishes (one attribute assignment of an immutable tuple) at
the first exchange after the link asked for one (``snapshot_wanted``: at each of its wake-ups,
one of them just before every telemetry slot), or when arming or the mode changed and queues events (arm, start, new plan, parameter change) that the flight
loop drains once per tick. Frames that do not parse are dropped and counted; datagrams beyond
``MAX_DATAGRAMS_PER_S`` are read and dropped (a flood cannot starve the flight loop).

Signing (``GroundLinkConfig.signing_key``; contracts/ground/signing.py): a keyed link signs every
frame it sends (link id 0 on the GCS port, 1 on the API port; one timestamp clock for both) and
passes on only frames that verify (or RADIO_STATUS unsigned); the rest are dropped without reply
and counted per reason (``signing_rejected``, in the log and NAMED_VALUE_INT SIG_DROP).
SETUP_SIGNING is honoured only as a key rotation on a keyed link (it verified with the current
key); an unkeyed link never takes a key from the network.
GCS heartbeats (MAV_TYPE_GCS, any port) feed the link-loss monitor (autopilot/ground/link_loss.py)
on this thread's wall clock; LinkLost / LinkRegained go to the flight loop with the other events.
"""
from __future__ import annotations

import collections
import math
import select
import socket
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable, TextIO

from autopilot.ground.command_protocol import (ArmRequested, CommandServer, MessageIntervalRequested,
                                               MissionCurrentRequested, VehicleStatus)
from autopilot.mission.geofence import NO_FENCE, Geofence, GeofenceError, fence_from_items
from autopilot.mission.flight_manager import VehiclePose
from autopilot.mission.nav_plan import GeoHome, NavItemError, steps_from_items
from autopilot.ground.link_loss import GcsLinkMonitor
from autopilot.mission.flight_plan import FlightPlanError
from autopilot.mission.rally import rally_from_items
from autopilot.ground.mission_protocol import MissionServer, validate_fence, validate_mission, validate_rally
from autopilot.ground.param_protocol import ParamEntry, ParamServer
from autopilot.ground.fast_frames import frame, packer, payload_of, signed_frame
from autopilot.ground.telemetry import GpsModel, LinkFigures, Snapshot, fields, messages
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.mission_items import PlanError, helix_seq
from contracts.ground.mission_transfer import FENCE, MISSION, RALLY
from contracts.ground.modes import FlightMode
from contracts.ground.signing import SigningClock, SigningVerifier, Verdict, pack_signed, sign_with
from contracts.ground.step import Step, statustext
from contracts.ground.telemetry_rates import DEFAULT_INTERVALS_S
from contracts.mission import Mission
from contracts.mission_check import vehicle_inside_envelope

MAX_DATAGRAMS_PER_S = 2000.0
#: a peer that sent nothing the link accepted for this long gets no more telemetry [s] (wall)
PEER_TIMEOUT_S = 10.0
UID_BASE = 0x4845584100000000  # "HEXA" + sysid
#: the link asks the flight loop for a fresh snapshot this long before a telemetry slot [s] (wall)
SNAPSHOT_LEAD_S = 0.004


def _name_os_thread(name: str) -> None:
    """Give the calling thread its name in the kernel too (``top -H``, /proc/PID/task/*/comm;
    Python before 3.14 names only its own Thread object). Linux only; elsewhere a no-op."""
    try:
        import ctypes
        ctypes.CDLL(None).prctl(15, name.encode()[:15], 0, 0, 0)   # PR_SET_NAME
    except (OSError, AttributeError):
        pass


@dataclass(frozen=True)
class GroundLinkConfig:
    instance: int
    host: str = "127.0.0.1"
    gcs_local_port: int = 18570   # + instance
    gcs_remote_port: int = 14550  # shared by all vehicles
    api_local_port: int = 14580   # + instance
    api_remote_port: int = 14540  # + instance
    home_lat_deg: float = 47.397742
    home_lon_deg: float = 8.545594
    home_alt_m: float = 488.0
    ground_contact: bool = True   # False for the paper plant, which has no ground
    takeoff_land: str | None = None  # None: NAV_TAKEOFF / NAV_LAND / LAND / RTL flown (flight plans)
    signing_key: bytes | None = None  # MAVLink 2 signing secret key (32 bytes); None: unsigned link
    gps: GpsModel = GpsModel()        # the scenario's position noise (GPS_RAW_INT fix and accuracy)


@dataclass(frozen=True)
class ParamChanged:
    name: str
    value: float


class _Port:
    """One UDP socket of the link with its MAVLink sender and the peers that talked to it."""

    def __init__(self, name: str, host: str, local: int, remote: int, sysid: int,
                 pack: Callable[[object, object], bytes], link_id: int, key: bytes | None) -> None:
        self.name = name
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, local))
        except OSError as err:
            self.sock.close()
            raise OSError(err.errno, f"{name} link: cannot bind UDP {host}:{local} ({err.strerror}); "
                                     f"is another vehicle with system id {sysid} running?") from None
        self.sock.setblocking(False)
        self.default_peer = (host, remote)
        self.peers: dict[tuple[str, int], float] = {}
        self.tx = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
        sign_with(self.tx, key, link_id)
        self._pack = pack

    def next_seq(self) -> int:
        """This link's sequence number for the frame being sent, then advanced: one counter per
        link, as a MAVLink channel (pymavlink's pack reads it but only its send advances it)."""
        seq = self.tx.seq
        self.tx.seq = (seq + 1) & 0xFF
        return seq

    def _packed(self, msg) -> bytes:
        data = self._pack(msg, self.tx)
        self.next_seq()
        return data

    def send(self, msg, addr) -> None:
        try:
            self.sock.sendto(self._packed(msg), addr)
        except OSError:
            pass  # nobody listening on that UDP port: normal for a GCS that is not running

    def broadcast(self, msg) -> None:
        self.broadcast_frames([self._packed(msg)])

    def broadcast_frames(self, frames: list[bytes]) -> None:
        """Each frame, in order, to the default destination and every live peer."""
        now = time.monotonic()
        for addr in [a for a, t in self.peers.items() if now - t > PEER_TIMEOUT_S]:
            del self.peers[addr]   # gone quiet: a ground station beats at 1 Hz, a dead one is dropped
        sendto = self.sock.sendto
        for addr in {self.default_peer, *self.peers}:
            for data in frames:
                try:
                    sendto(data, addr)
                except OSError:
                    pass


class GroundLink:
    """The ground link of one vehicle (start() runs its thread; stop() ends it)."""

    def __init__(self, cfg: GroundLinkConfig, params: Callable[[], list[ParamEntry]],
                 param_setter: Callable[[str, float], "str | None"],
                 envelope_check: Callable[[Mission], "str | None"] | None = None,
                 link_loss_s: Callable[[], float] = lambda: 10.0, log: TextIO = sys.stderr) -> None:
        """``envelope_check(mission)``: None if the vehicle can hold the mission's envelope, else
        the reason (autopilot/control/envelope_feasibility.py); run at upload (refused: MISSION_ACK
        INVALID + STATUSTEXT) and at arming and mission start (refused: COMMAND_ACK DENIED + STATUSTEXT).
        ``link_loss_s()``: COM_DL_LOSS_T now [s].
        ``plan_check`` (attribute, None: only the items' own rules): ``plan_check(pose, mission,
        nav_items, helix_seq, rally_w_m)`` builds the flight plan a mission start from ``pose``
        (autopilot/mission/flight_manager.py VehiclePose) would fly, raising FlightPlanError when
        it cannot be flown (FlightManager.mission_plan); run at upload (refused: MISSION_ACK with
        the item's code, else INVALID) and at mission start (refused: COMMAND_ACK DENIED)."""
        self.cfg = cfg
        self.envelope_check = envelope_check
        self.plan_check: Callable[..., object] | None = None
        self.link_loss_s = link_loss_s
        self.log = log
        self.sysid = cfg.instance + 1
        self.origin = GeoHome(cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m)  # W origin
        self.verifier = SigningVerifier(cfg.signing_key) if cfg.signing_key is not None else None
        self.signing_clock = SigningClock()
        self.signing_rejected: collections.Counter = collections.Counter()
        self.link_monitor = GcsLinkMonitor()
        i = cfg.instance
        key = cfg.signing_key
        self.ports = [_Port("GCS", cfg.host, cfg.gcs_local_port + i, cfg.gcs_remote_port, self.sysid, self._pack, 0,
                            key)]
        try:
            self.ports.append(_Port("API", cfg.host, cfg.api_local_port + i, cfg.api_remote_port + i, self.sysid,
                                    self._pack, 1, key))
        except OSError:
            self.ports[0].sock.close()
            raise
        self.events: collections.deque = collections.deque()      # link -> flight loop
        self.events_out: collections.deque = collections.deque()  # flight loop -> link
        self.snapshot: Snapshot | None = None
        # set by this thread when it is about to read the snapshot: the flight loop then publishes a
        # fresh one at its next exchange (and otherwise builds none: nothing per exchange that the
        # link does not read)
        self.snapshot_wanted = True
        # why arming is refused while no snapshot is published; the raw feed's flight loop sets its
        # estimator's (autopilot/ground/estimator_report.py NOT_ALIGNED: no snapshot before alignment)
        self.no_state_reason: str = "no state from the simulator yet"
        self.missions = MissionServer(self.sysid, validators={MISSION: self._validate_mission,
                                                              FENCE: self._validate_fence,
                                                              RALLY: self._validate_rally})
        self.params = ParamServer(self.sysid, params, self._set_param(param_setter))
        no_ground = "the decoupled paper plant has no ground to take off from or land on"
        self.commands = CommandServer(self.sysid, UID_BASE + self.sysid, self._arm_check,
                                      takeoff_land=cfg.takeoff_land or (None if cfg.ground_contact else no_ground),
                                      start_check=self._start_check)
        for p in self.ports:   # telemetry rates are per link, as PX4's (SET_MESSAGE_INTERVAL on one link)
            p.intervals = dict(DEFAULT_INTERVALS_S)
            p.next_due = {mid: 0.0 for mid in p.intervals}
        self.dropped_frames = 0
        self.flood_dropped = 0
        self._last_home = None
        self._last_shown = None   # (armed, mode) of the last snapshot the telemetry read
        self._arm_pending: tuple[bool, int] | None = None   # (armed, snapshot tick when accepted)
        self._prearm_ok, self._prearm_due = False, 0.0
        self._load, self._load_t, self._load_cpu = 0, time.monotonic(), time.process_time()
        # telemetry: message id -> (snapshot, figures, payloads) of its last composition
        self._composed: dict[int, tuple] = {}
        self.received = 0
        self._bucket = MAX_DATAGRAMS_PER_S
        self._bucket_t = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"ground-link-{self.sysid}", daemon=True)

    # ------------------------------------------------------------------ API for the flight loop

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        for p in self.ports:
            p.sock.close()
        if self.signing_rejected:
            print(f"hexa-autopilot {self.sysid}: signing dropped {sum(self.signing_rejected.values())} frames ("
                  + ", ".join(f"{v.value} {n}" for v, n in sorted(self.signing_rejected.items(),
                                                                  key=lambda kv: kv[0].value)) + ")",
                  file=self.log, flush=True)

    @property
    def fence(self) -> Geofence:
        decoded = self.missions.decoded(FENCE)
        return decoded if isinstance(decoded, Geofence) else NO_FENCE

    def announce(self, text: str, severity: int = M.MAV_SEVERITY_INFO) -> None:
        """STATUSTEXT to every peer (called from the flight loop; queued for the link thread)."""
        self.events_out.append(("text", text, severity))

    def item_reached(self, seq: int) -> None:
        """MISSION_ITEM_REACHED(seq), and MISSION_CURRENT moves on to the next item."""
        self.events_out.append(("reached", seq))

    def mission_state(self, state: int) -> None:
        """MISSION_CURRENT.mission_state: ACTIVE while flying a mission, COMPLETE when it is done
        (the helix flown, or landed and disarmed after it)."""
        self.events_out.append(("state", state))

    # ------------------------------------------------------------------ machines' callbacks

    def _set_param(self, setter):
        def set_param(name: str, value: float) -> str | None:
            reason = setter(name, value)
            if reason is None:
                self.events.append(ParamChanged(name, value))
            return reason
        return set_param

    def _validate_mission(self, items):
        """The MISSION validator: decoded as every vehicle decodes it, then the envelope against
        this vehicle's loop (``envelope_check``), then the flight plan it makes (``_flight_problem``)."""
        mission, nav = validate_mission(items)
        if mission is not None and self.envelope_check is not None:
            reason = self.envelope_check(mission)
            if reason is not None:
                raise PlanError(M.MAV_MISSION_INVALID, None, f"envelope not holdable: {reason}")
        err = self._flight_problem(mission, nav, helix_seq(items))
        if err is not None:
            raise err
        return mission, nav

    def _flight_problem(self, mission, nav, helix_seq: int) -> PlanError | None:
        """Why a mission start from the vehicle's pose now could not fly this plan (None: it can):
        the flight plan built as the flight manager builds it (``plan_check``; before the first
        state, from rest at the W origin), or without one the items' flight steps about home
        (nav_plan.steps_from_items)."""
        s = self.snapshot
        rally = self.missions.decoded(RALLY) or ()
        pose = (VehiclePose(s.pos_w_m, s.euler_rad[2], s.on_ground) if s is not None
                else VehiclePose((0.0, 0.0, 0.0), 0.0, self.cfg.ground_contact))
        try:
            if self.plan_check is not None:
                self.plan_check(pose, mission, nav, helix_seq, rally)
            elif nav:
                steps_from_items(nav, self.origin, mission, helix_seq)
        except NavItemError as err:
            return PlanError(err.result, err.seq, err.reason)
        except FlightPlanError as err:
            return PlanError(M.MAV_MISSION_INVALID, None, f"cannot be flown: {err}")
        return None

    def _start_check(self) -> str | None:
        """The mission start's own check (after ``_arm_check``): the stored plan still makes a
        flight plan from where the vehicle is now (``_flight_problem``)."""
        decoded = self.missions.decoded(MISSION)
        if not decoded:
            return None
        err = self._flight_problem(decoded[0], decoded[1], helix_seq(self.missions.plan(MISSION)))
        return None if err is None else str(err)

    def _validate_fence(self, items):
        """The FENCE validator: the items must describe zones this vehicle can enforce."""
        validate_fence(items)
        try:
            return fence_from_items(items, self.origin)
        except GeofenceError as err:
            raise PlanError(err.result, err.seq, err.reason) from None

    def _validate_rally(self, items):
        """The RALLY validator: rally points the vehicle can fly to (W positions)."""
        validate_rally(items)
        try:
            return rally_from_items(items, self.origin)
        except NavItemError as err:
            raise PlanError(err.result, err.seq, err.reason) from None
        except FlightPlanError as err:
            raise PlanError(M.MAV_MISSION_INVALID, None, str(err)) from None

    def _pack(self, msg, tx) -> bytes:
        return pack_signed(msg, tx, self.signing_clock, time.time(),
                           self.verifier.newest_ts if self.verifier is not None else 0)

    def _arm_check(self) -> str | None:
        decoded = self.missions.decoded(MISSION)
        mission, nav = (decoded[0], decoded[1]) if decoded else (None, [])
        if mission is None and not nav:
            return "no mission loaded (a helix with its envelope, or ordinary items)"
        if mission is not None and self.envelope_check is not None:
            reason = self.envelope_check(mission)  # parameters may have changed since the upload
            if reason is not None:
                return f"envelope not holdable: {reason}"
        s = self.snapshot
        if s is None:
            return self.no_state_reason
        if not s.link_ok:
            return "the lockstep link to the simulator is down"
        fence = self.fence.arming_problem(s.pos_w_m)   # this link's fence: fresh even before the flight loop has it
        if fence is not None:
            return fence
        if s.arm_block is not None:
            return s.arm_block
        # a vehicle on the ground that can take off flies into its envelope (flight plan): no check
        takes_off = s.on_ground and self.cfg.ground_contact and self.cfg.takeoff_land is None
        if mission is not None and not takes_off and not nav:
            probs = vehicle_inside_envelope(mission, self.cfg.instance, s.pos_w_m, 0.0)
            if probs:
                return str(probs[0])
        return None

    def _status(self) -> VehicleStatus:
        s = self.snapshot
        armed = bool(s and s.armed)
        # an accepted arm / disarm the flight loop has not applied yet (it drains events at its next
        # tick, then publishes): the next command must see it, or an ARM then DISARM in quick
        # succession would ACK the disarm as a no-op and leave the vehicle armed
        if self._arm_pending is not None and s is not None:
            want, at_tick = self._arm_pending
            if s.ticks <= at_tick:
                armed = want
            else:
                self._arm_pending = None
        # the decoupled paper plant has no ground: a vehicle not flying a mission counts as landed
        landed = s is None or s.on_ground or not armed or (not self.cfg.ground_contact and not s.flying_mission)
        return VehicleStatus(armed=armed, landed=bool(landed),
                             mode=s.mode if s else FlightMode.READY,
                             mission_items=len(self.missions.plan(MISSION)),
                             home=next(iter(messages(M.MAVLINK_MSG_ID_HOME_POSITION, s, self.origin, self.cfg.gps,
                                                     LinkFigures())), None),
                             estimator=next(iter(messages(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS, s, self.origin,
                                                          self.cfg.gps, LinkFigures())), None))

    # ------------------------------------------------------------------ the thread

    def _run(self) -> None:
        _name_os_thread(self._thread.name)
        socks = {p.sock: p for p in self.ports}
        while not self._stop.is_set():
            now = time.monotonic()
            wait = max(0.0, min((t for p in self.ports for t in p.next_due.values()), default=now + 0.05) - now)
            self.snapshot_wanted = True
            if wait > SNAPSHOT_LEAD_S:   # wake once just before a telemetry slot, to ask for a fresh snapshot
                wait -= SNAPSHOT_LEAD_S
            try:
                ready, _, _ = select.select(list(socks), [], [], min(wait, 0.05))
            except (OSError, ValueError):
                return
            now = time.monotonic()
            for sock in ready:
                self._drain(socks[sock], now)
            self._emit(self.missions.tick(now), None, None)
            lost = self.link_monitor.poll(now, self.link_loss_s())
            if lost is not None:
                print(f"hexa-autopilot {self.sysid}: ground station link lost (no GCS heartbeat for "
                      f"{lost.silent_s:.1f} s, wall clock)", file=self.log, flush=True)
                self.events.append(lost)
            self._flush_flight_events()
            self._telemetry(now)

    def _drain(self, port: _Port, now: float) -> None:
        for _ in range(256):
            try:
                data, addr = port.sock.recvfrom(4096)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            # token bucket: at most MAX_DATAGRAMS_PER_S processed, the rest read and dropped
            self._bucket = min(MAX_DATAGRAMS_PER_S, self._bucket + (now - self._bucket_t) * MAX_DATAGRAMS_PER_S)
            self._bucket_t = now
            if self._bucket < 1.0:
                self.flood_dropped += 1
                continue
            self._bucket -= 1.0
            # a fresh parser per datagram: a truncated or garbled datagram cannot leave bytes in
            # a parser buffer that would corrupt the next, well-formed one (UDP carries whole frames)
            parser = M.MAVLink(None)
            parser.robust_parsing = True
            try:
                msgs = parser.parse_buffer(data) or []
            except Exception:  # pymavlink raises MAVError and struct errors on some garbage
                self.dropped_frames += 1
                continue
            for msg in msgs:
                kind = msg.get_type()
                if kind in ("BAD_DATA",) or kind.startswith("UNKNOWN"):
                    self.dropped_frames += 1
                    continue
                verdict = None
                if self.verifier is not None:
                    verdict = self.verifier.check(bytes(msg.get_msgbuf()), time.time())
                    if not verdict.passes:
                        self._rejected(verdict, msg, addr)
                        continue
                self.received += 1
                # telemetry goes to senders of frames that verified: an unsigned RADIO_STATUS passes
                # but must not enrol its sender (peers are never dropped: a stream of them from new
                # ports would multiply every telemetry send)
                if verdict is None or verdict is Verdict.ACCEPTED:
                    port.peers[addr] = now
                self._dispatch(msg, port, addr, now)

    def _rejected(self, verdict: Verdict, msg, addr) -> None:
        """A frame the key refuses: counted, no reply; the first of each reason is logged."""
        self.signing_rejected[verdict] += 1
        if self.signing_rejected[verdict] == 1:
            print(f"hexa-autopilot {self.sysid}: signing: dropped {msg.get_type()} from system "
                  f"{msg.get_srcSystem()} at {addr[0]}:{addr[1]} ({verdict.value}); further drops are counted "
                  f"(NAMED_VALUE_INT SIG_DROP)", file=self.log, flush=True)

    def _setup_signing(self, msg, port: _Port, addr) -> None:
        """SETUP_SIGNING: a key rotation, honoured only on a keyed link (the frame verified with
        the current key, or it would not have got here)."""
        if msg.target_system != self.sysid:
            return
        if self.verifier is None:
            self._emit(Step(statustext("signing: this vehicle has no key and takes none from the network",
                                       M.MAV_SEVERITY_WARNING)), port, addr)   # > 50 chars: chunked
            print(f"hexa-autopilot {self.sysid}: SETUP_SIGNING from {addr[0]}:{addr[1]} refused (no key set)",
                  file=self.log, flush=True)
            return
        key = bytes(msg.secret_key)
        if not any(key):
            self._emit(Step(statustext("signing: a zero key is refused; restart without a key to stop signing",
                                       M.MAV_SEVERITY_WARNING)), port, addr)
            return
        self.verifier.key = key
        self.signing_clock.last_sent = max(self.signing_clock.last_sent, int(msg.initial_timestamp))
        for p in self.ports:
            p.tx.signing.secret_key = key
        print(f"hexa-autopilot {self.sysid}: signing key rotated by system {msg.get_srcSystem()}", file=self.log,
              flush=True)
        self._emit(Step(statustext("signing: key rotated", M.MAV_SEVERITY_NOTICE)), None, None)

    def _dispatch(self, msg, port: _Port, addr, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type == M.MAV_TYPE_GCS:
                regained = self.link_monitor.heard(now)
                if regained is not None:
                    print(f"hexa-autopilot {self.sysid}: ground station link regained", file=self.log, flush=True)
                    self.events.append(regained)
        elif kind == "SETUP_SIGNING":
            self._setup_signing(msg, port, addr)
        elif kind.startswith("MISSION_"):
            self._emit(self.missions.handle(msg, now), port, addr)
        elif kind.startswith("PARAM_"):
            self._emit(self.params.handle(msg, now), port, addr)
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._emit(self.commands.handle(msg, now, self._status()), port, addr)
        elif kind == "FILE_TRANSFER_PROTOCOL" and msg.target_system in (0, self.sysid):
            # MAVLink-FTP is not offered: NAK (opcode 129) so MAVProxy falls back at once
            payload = bytearray(msg.payload)
            seq = payload[0] | (payload[1] << 8)
            nak = bytearray(251)
            nak[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
            nak[3] = 129       # NAK
            nak[4] = 1         # size
            nak[5] = payload[3]  # req_opcode
            nak[12] = 7        # error: MAV_FTP_ERR_UNKNOWNCOMMAND (8 is FILEEXISTS)
            port.send(M.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(), msg.get_srcComponent(),
                                                               list(nak)), addr)

    def _emit(self, step: Step, port: _Port | None, addr) -> None:
        for m in step.messages:  # replies go to the requester; unsolicited output to every peer
            if port is None or addr is None:
                for p in self.ports:
                    p.broadcast(m)
            else:
                port.send(m, addr)
        for ev in step.events:
            if isinstance(ev, MessageIntervalRequested):
                # the link the request came on (PX4 scopes message intervals per link)
                for p in ([port] if port is not None else self.ports):
                    if ev.interval_us < 0:
                        p.intervals.pop(ev.message_id, None)
                    elif ev.interval_us == 0:
                        if ev.message_id in DEFAULT_INTERVALS_S:
                            p.intervals[ev.message_id] = DEFAULT_INTERVALS_S[ev.message_id]
                    else:
                        p.intervals[ev.message_id] = ev.interval_us / 1e6
                    p.next_due = {mid: p.next_due.get(mid, 0.0) for mid in p.intervals}
            elif isinstance(ev, MissionCurrentRequested):
                self._emit(self.missions.set_current(ev.seq), None, None)
            else:
                if isinstance(ev, ArmRequested) and self.snapshot is not None:
                    self._arm_pending = (ev.arm, self.snapshot.ticks)
                self.events.append(ev)

    def _flush_flight_events(self) -> None:
        while self.events_out:
            item = self.events_out.popleft()
            if item[0] == "text":
                self._emit(Step(statustext(item[1], item[2])), None, None)
            elif item[0] == "reached":
                self._emit(self.missions.item_reached(item[1]), None, None)
                if item[1] + 1 < len(self.missions.plan(MISSION)):
                    self._emit(self.missions.set_current(item[1] + 1), None, None)
            elif item[0] == "state":
                self._emit(self.missions.set_mission_state(item[1]), None, None)

    # ------------------------------------------------------------------ telemetry

    def _telemetry(self, now: float) -> None:
        s = self.snapshot
        home = s.home_w_m if s is not None else None
        if home != self._last_home:
            for p in self.ports:
                if M.MAVLINK_MSG_ID_HOME_POSITION in p.intervals:
                    p.next_due[M.MAVLINK_MSG_ID_HOME_POSITION] = 0.0   # home moved (armed): say so at once
            self._last_home = home
        shown = (s.armed, s.mode) if s is not None else None
        if shown != self._last_shown:
            # armed state or mode changed: HEARTBEAT at once, besides the 1 Hz stream, so a log
            # that reads arming from heartbeats sees a disarmed gap shorter than a second
            # (GROUND_LINK.md "Heartbeat and identity"); 0.0 keeps the stream's whole-second grid
            for p in self.ports:
                if M.MAVLINK_MSG_ID_HEARTBEAT in p.intervals:
                    p.next_due[M.MAVLINK_MSG_ID_HEARTBEAT] = 0.0
            self._last_shown = shown
        if all(now < min(p.next_due.values(), default=math.inf) for p in self.ports):
            return   # the wake-up before a slot (snapshot_wanted) or a datagram: nothing is due
        figures = None
        made: dict[int, list[bytes]] = {}   # one composition per message per pass, shared by the links
        composed = self._composed
        for p in self.ports:
            out: list[bytes] = []
            signed = p.tx.signing.sign_outgoing
            for mid, interval in p.intervals.items():
                due = p.next_due.get(mid, 0.0)
                if now < due:
                    continue
                # the next slot of this message's grid (no drift from the loop's lateness; after a stall
                # the missed slots are skipped, not sent in a burst): streams with commensurate
                # intervals keep meeting in the same pass, so they share a snapshot and a stamp
                p.next_due[mid] = due + (math.floor((now - due) / interval) + 1) * interval
                payloads = made.get(mid)
                if payloads is None:
                    if mid == M.MAVLINK_MSG_ID_MISSION_CURRENT:
                        payloads = [payload_of(self.missions.mission_current())]
                    else:
                        if figures is None:
                            figures = self._figures(now)
                        # the same snapshot (object: its vectors may be arrays) and figures as the
                        # last composition: the same payloads
                        last = composed.get(mid)
                        if last is not None and last[0] is s and last[1] == figures:
                            payloads = last[2]
                        else:
                            pk = packer(mid) if mid in M.mavlink_map else None
                            payloads = [pk.payload(a) for a in fields(mid, s, self.origin, self.cfg.gps, figures)] \
                                if pk is not None else []
                            composed[mid] = (s, figures, payloads)
                    made[mid] = payloads
                if not payloads:
                    continue
                if signed:
                    out += self._signed_frames(p, mid, payloads)
                else:
                    out += [frame(mid, pl, p.next_seq(), self.sysid, p.tx.srcComponent) for pl in payloads]
            if out:
                p.broadcast_frames(out)

    def _signed_frames(self, p: _Port, mid: int, payloads: list[bytes]) -> list[bytes]:
        """The frames of ``payloads`` signed for port ``p``, each with the next timestamp (as ``_pack``)."""
        sig = p.tx.signing
        newest = self.verifier.newest_ts if self.verifier is not None else 0
        return [signed_frame(mid, pl, p.next_seq(), self.sysid, p.tx.srcComponent, sig.secret_key, sig.link_id,
                             self.signing_clock.next(time.time(), newest)) for pl in payloads]

    def _figures(self, now: float) -> LinkFigures:
        cpu = time.process_time()
        if now - self._load_t >= 1.0:   # the process's CPU share over the last second or more
            self._load = int(round(1000.0 * (cpu - self._load_cpu) / (now - self._load_t)))
            self._load_t, self._load_cpu = now, cpu
        # the arm check (envelope check included) for SYS_STATUS's PREARM bit: once a second while
        # disarmed; armed, the bit keeps the verdict the vehicle armed on
        s = self.snapshot
        if now >= self._prearm_due and not (s is not None and s.armed):
            self._prearm_ok, self._prearm_due = self._arm_check() is None, now + 1.0
        return LinkFigures(self.dropped_frames + self.flood_dropped, sum(self.signing_rejected.values()),
                           self._load, self._prearm_ok, self.cfg.ground_contact)
