"""One vehicle's autopilot process loop (thin shell): lockstep link + fleet bus + core.

Per lockstep tick (read -> compute -> write):
  read     the tick bundle (state at t_k, float32 on the wire) and the relayed bus sequence
           numbers of tick k-1; wait (bounded) until the fleet bus holds exactly the message
           each in-neighbour announced (delivery rule, autopilot/bus/fleet_bus.py);
  compute  ``VehicleTick.step`` (autopilot/vehicle_tick.py: flight manager, controller, broadcast
           trigger), the same exchange the in-process runners call;
  write    publish the neighbour state if the trigger fired, then NAMED_VALUE_INT BUS_SEQ and
           HIL_ACTUATOR_CONTROLS(time_usec = t_k) in one TCP write.

Neighbour loss (liveliness DELETE, or a wait that ends in NeighbourLost): the vehicle removes
that in-neighbour's edge from its own consensus (its weight leaves z1 and d̄_i) and says so on
stderr. If the remaining graph gives it no path to the leader, it sets its leader gain to 1 —
it then tracks its own reference directly (docs/controller.md §11) — and reports that.
Loss handling is driven by wall-clock liveliness, so a run with a loss is not reproducible
tick for tick; a run without one is. With a ground link the loss is also announced (STATUSTEXT).

Failsafes (with a ground link; autopilot/mission/failsafe.py): each tick after the answer is sent,
``VehicleTick.after`` runs ``Failsafes.step``, which sees the pose, home (where the mission or take-off started), the margins and
the link-loss events the ground link queued; a mode it asks for is applied to the flight manager
like a ground station's (flown from the next tick by the same stop / return / land segments),
and its texts go out as STATUSTEXT and to the log.
"""
from __future__ import annotations

import dataclasses
import sys
from typing import TextIO

from autopilot.control.broadcast_trigger import BroadcastTriggerParams
from autopilot.mission.failsafe import Failsafes
from autopilot.mission.geofence import NO_FENCE
from autopilot.control.graph import CommunicationGraph
from autopilot.params.vehicle_params import with_param
from autopilot.control.vehicle_controller import Measurement, NeighbourState, VehicleControllerConfig
from autopilot.bus.fleet_bus import NeighbourLost, NeighbourTimeout
from autopilot.mission.flight_manager import FlightManager
from autopilot.ground.command_protocol import (ArmRequested, LandRequested, MissionStartRequested, ModeRequested,
                                               TakeoffRequested)
from autopilot.ground.estimator_report import NOT_ALIGNED, arming_problem as estimator_arming_problem
from autopilot.ground.link_loss import LinkLost, LinkRegained
from autopilot.ground.mission_protocol import PlanAccepted, PlanCleared
from autopilot.ground.link import ParamChanged, Snapshot
from autopilot.lockstep_client import LockstepClient
from autopilot.vehicle_record import VehicleRecorder, estimate_row
from autopilot.vehicle_tick import VehicleTick
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.mission_items import helix_seq
from contracts.lockstep_codec import (BUS_SEQ_NAME, MSG_DEBUG_FLOAT_ARRAY, actuator_frame, bus_seq_frame,
                                      decode_bus_seqs)
from contracts.mission import Mission


_NO_POSE = (0.0, 0.0, 0.0)   # before the navigator aligned (the vehicle cannot be flying)


class VehicleRunError(RuntimeError):
    """A fault of this vehicle's run (one line for the user)."""


def drop_neighbour(cfg: VehicleControllerConfig, graph: CommunicationGraph, lost: set[int],
                   log: TextIO) -> VehicleControllerConfig:
    """The configuration without the lost in-neighbours (0-based indices), per the module rule."""
    i = cfg.instance
    keep = [(m, w) for m, w in zip(cfg.in_neighbours, cfg.weights) if m not in lost]
    leader_gain = cfg.leader_gain
    reachable = graph.reachable_from_leader(removed_vehicles=frozenset(lost))
    if leader_gain == 0.0 and (i not in reachable or not keep):
        leader_gain = 1.0
        print(f"hexa-autopilot {i + 1}: no path to the leader left (lost {sorted(m + 1 for m in lost)}); "
              f"flying its own reference (leader gain set to 1)", file=log, flush=True)
    return dataclasses.replace(cfg, in_neighbours=tuple(m for m, _ in keep), weights=tuple(w for _, w in keep),
                               leader_gain=leader_gain)


_USER_MODE_EVENTS = (LandRequested, MissionStartRequested, ModeRequested, TakeoffRequested)


def _apply_link_events(link, flight: FlightManager, cfg: VehicleControllerConfig, time_us: int,
                       log: TextIO, failsafes: Failsafes | None = None) -> VehicleControllerConfig:
    """Drain what the ground link queued since the last tick (arm, start, plan, parameters,
    link loss)."""
    while link.events:
        ev = link.events.popleft()
        if failsafes is not None:
            if isinstance(ev, LinkLost):
                failsafes.on_link_lost(ev.silent_s)
                continue
            if isinstance(ev, LinkRegained):
                failsafes.on_link_regained()
                continue
            if isinstance(ev, _USER_MODE_EVENTS):
                failsafes.user_mode()
            elif isinstance(ev, ArmRequested) and not ev.arm:
                failsafes.disarmed()
        elif isinstance(ev, (LinkLost, LinkRegained)):
            continue
        if isinstance(ev, PlanAccepted):
            if ev.mission_type == 1 and failsafes is not None:
                failsafes.fence = ev.decoded
            if ev.mission_type == 2:
                flight.rally_w_m = tuple(ev.decoded)
            if ev.mission_type != 0:
                continue
            mission = ev.decoded[0] if ev.decoded else None
            flight.set_plan(mission, helix_seq(ev.items), ev.decoded[1] if ev.decoded else ())
            if mission is not None and not flight.flying_mission:
                cfg = dataclasses.replace(cfg, mission=mission)
                flight.offset_m = cfg.offset_m  # the plan carries every vehicle's offset
        elif isinstance(ev, PlanCleared):
            if ev.mission_type in (0, 255):
                flight.set_plan(None)
            if ev.mission_type in (1, 255) and failsafes is not None:
                failsafes.fence = NO_FENCE
            if ev.mission_type in (2, 255):
                flight.rally_w_m = ()
        elif isinstance(ev, ParamChanged):
            cfg = dataclasses.replace(cfg, params=with_param(cfg.params, ev.name, ev.value))
            flight.acceptance_m = cfg.params.nav_acceptance_m
            if failsafes is not None:
                failsafes.params = cfg.params.failsafe
        else:
            flight.apply(ev, time_us)
    return cfg


def _mission_state(flight: FlightManager) -> int:
    """MISSION_CURRENT.mission_state of the flight: NO_MISSION, NOT_STARTED, ACTIVE, COMPLETE. A plan
    that ends on the ground is complete once the vehicle has landed and disarmed: its reference can
    reach the plan's end first (on the raw feed the land detector confirms contact 0.3 s later)."""
    if flight.mission is None and not flight.nav_items:
        return M.MISSION_STATE_NO_MISSION
    if flight.flying_mission:
        return M.MISSION_STATE_ACTIVE
    if flight.landed:
        return M.MISSION_STATE_COMPLETE
    if flight.done:
        landing = flight.armed and flight.plan is not None and flight.plan.touchdown_s is not None
        return M.MISSION_STATE_ACTIVE if landing else M.MISSION_STATE_COMPLETE
    return M.MISSION_STATE_NOT_STARTED


def run_vehicle(client: LockstepClient, bus, cfg: VehicleControllerConfig, graph: CommunicationGraph,
                mission: Mission, broadcast: BroadcastTriggerParams, n_vehicles: int,
                recorder: VehicleRecorder, neighbour_timeout_s: float = 5.0,
                log: TextIO = sys.stderr, max_ticks: int | None = None, link=None,
                flight: FlightManager | None = None, failsafes: Failsafes | None = None, navigator=None) -> int:
    """Lockstep until the simulator closes the link (normal end) or ``max_ticks``; returns ticks run.

    ``bus`` is a FleetBus or None (a vehicle with no neighbours in a fleet of one); ``link`` the
    GroundLink or None; ``flight`` decides when the controller flies (default: autostart, i.e.
    the scenario's mission from the first tick, as ``hexa-fleet run`` and the in-process runner);
    ``failsafes`` the vehicle's failsafe machine (with a ground link; module docstring);
    ``navigator`` the raw feed's estimator (autopilot/estimation/navigator.py; None: the state feed).
    On the raw feed the vehicle flies, reports and checks its failsafes on its estimate; the
    bundle's truth (HIL_STATE_QUATERNION) is never read."""
    sysid = cfg.instance + 1
    flight = flight or FlightManager(mission, autostart=True)
    vt = VehicleTick(cfg, flight, broadcast, failsafes, publishes=bus is not None, navigator=navigator)
    recv = client.recv_raw if navigator is not None else client.recv_vehicle
    announced_state = None
    shown = (None, None)   # (armed, mode) of the last snapshot published to the ground link
    lost: set[int] = set()
    sysid_of = {m: m + 1 for m in range(n_vehicles)}
    prev_used: dict[int, int] = {}
    ticks = 0
    last_answer = b""
    last_us = None
    link_ready = False   # the first snapshot is on the ground link
    if link is not None and navigator is not None:
        link.no_state_reason = NOT_ALIGNED   # no snapshot before the navigator aligned
    while max_ticks is None or ticks < max_ticks:
        tick = recv()
        if tick.time_us == last_us:
            # a free-wheel resend of a tick already computed: answer it again, never recompute
            client.send_raw(last_answer)
            continue
        last_us = tick.time_us
        if link is not None:
            vt.cfg = _apply_link_events(link, flight, vt.cfg, tick.time_us, log, failsafes)
        # relayed sequence numbers of tick k-1 (absent at tick 0 or without a bus)
        seqs = None
        for f in tick.extras:
            if f.msg_id == MSG_DEBUG_FLOAT_ARRAY:
                _, seqs = decode_bus_seqs(f, n_vehicles)
        if bus is not None:
            for ev in bus.poll_events():
                if ev.kind == "lost" and (ev.sysid - 1) in vt.cfg.in_neighbours:
                    note = (f"neighbour sysid {ev.sysid} lost (liveliness gone) at t_sim = {tick.time_us / 1e6:.3f} s; "
                            f"dropping it from the consensus")
                    print(f"hexa-autopilot {sysid}: {note}", file=log, flush=True)
                    if link is not None:
                        link.announce(note, M.MAV_SEVERITY_WARNING)
                    lost.add(ev.sysid - 1)
                    vt.cfg = drop_neighbour(vt.cfg, graph, lost, log)
        neighbours: list[NeighbourState | None] = []
        in_neighbours = vt.cfg.in_neighbours
        if in_neighbours:
            required = {sysid_of[m]: (seqs[m] if seqs is not None else 0) for m in in_neighbours}
            try:
                got = bus.wait_for(required, neighbour_timeout_s)
            except NeighbourTimeout as err:  # NeighbourLost is a NeighbourTimeout
                if isinstance(err, NeighbourLost):
                    gone = {m for m in in_neighbours if sysid_of[m] in err.missing}
                    print(f"hexa-autopilot {sysid}: {err}; dropping {sorted(s + 1 for s in gone)}",
                          file=log, flush=True)
                    if link is not None:
                        link.announce(f"neighbour(s) {sorted(s + 1 for s in gone)} lost at t_sim = "
                                      f"{tick.time_us / 1e6:.3f} s; dropped from the consensus", M.MAV_SEVERITY_WARNING)
                    lost |= gone
                    vt.cfg = drop_neighbour(vt.cfg, graph, lost, log)
                    in_neighbours = vt.cfg.in_neighbours
                    continue_required = {sysid_of[m]: required[sysid_of[m]] for m in in_neighbours}
                    got = bus.wait_for(continue_required, neighbour_timeout_s)
                else:
                    raise VehicleRunError(f"tick t={tick.time_us / 1e6:.6f} s: {err}") from None
            for m in in_neighbours:
                s = sysid_of[m]
                neighbours.append(got[s])
                if got[s] is not None and prev_used.get(s) != got[s].seq:
                    recorder.bus_received += 1
                    prev_used[s] = got[s].seq
        if navigator is None:
            on_ground = tick.on_ground
            message = vt.step(tick.time_us, Measurement(tick.pos_w_m, tick.vel_w_mps, tick.euler_rad,
                                                        tick.omega_b_rps), on_ground, neighbours)
        else:
            message = vt.step_raw(tick.time_us, tick.sensors, neighbours)
            on_ground = navigator.land.landed
        meas, out, ref = vt.meas, vt.out, vt.ref
        if message is not None:
            bus.publish(message)
            recorder.bus_published = vt.pub_seq
        data = b""
        if bus is not None:
            data = bus_seq_frame(vt.pub_seq, client.next_seq(), sysid)
        # mode bit 7: the controller drives the actuators (armed and flying); clear while idle
        data += actuator_frame(tick.time_us, out.actuators, client.next_seq(), sysid, armed=ref is not None)
        client.send_raw(data)
        last_answer = data
        # bookkeeping after the answer is on its way: the simulator steps the fleet meanwhile
        texts = vt.after(tick.time_us, meas.pos_w_m if meas is not None else _NO_POSE,   # read only while flying
                         tick.battery.remaining_frac if tick.battery is not None else None)
        for severity, text in texts:
            print(f"hexa-autopilot {sysid}: {text}", file=log, flush=True)
            if link is not None:
                link.announce(text, severity)
        recorder.add(tick.time_us, out, ref, flight, texts, estimate_row(meas) if navigator is not None else None)
        if link is not None:
            while flight.notes:
                note = flight.notes.pop(0)
                print(f"hexa-autopilot {sysid}: {note}", file=log, flush=True)
                link.announce(note)
            while flight.reached:
                link.item_reached(flight.reached.pop(0))
            state = _mission_state(flight)
            if state != announced_state:
                link.mission_state(state)
                announced_state = state
            link.missions.uploads_denied = "flying a mission" if flight.flying_mission else None
            if meas is None or not (link.snapshot_wanted or flight.armed is not shown[0] or flight.mode is not shown[1]):
                ticks += 1
                continue   # nothing the link reads has been asked for (GroundLink.snapshot_wanted)
            link.snapshot_wanted = False
            shown = (flight.armed, flight.mode)
            ev, vi = vt.events, vt.violations
            est = navigator.status() if navigator is not None else None   # raw feed: the estimator's health
            link.snapshot = Snapshot(tick.time_us, meas.pos_w_m, meas.vel_w_mps, meas.euler_rad, meas.omega_b_rps,
                                     on_ground, flight.armed, flight.mode, flight.mission_time_s(tick.time_us),
                                     out.margin_frac, out.s1_m, (ev[0], ev[1], ev[2]), vt.pub_seq,
                                     recorder.bus_received, ticks + 1, (vi[0], vi[1], vi[2]),
                                     flight.flying_mission, True,
                                     failsafes is not None and failsafes.critical,
                                     failsafes.fence_status() if failsafes is not None and failsafes.fence_enabled
                                     else None,
                                     failsafes.envelope_episodes if failsafes is not None else 0,
                                     flight.home_w_m, sum(out.actuators) / 6.0 if vt.cfg.mode == "cascade" else 0.0,
                                     tick.battery,
                                     None if flight.armed else   # only read to arm: not computed in flight
                                     (est is not None and failsafes is not None
                                      and estimator_arming_problem(est, failsafes.params.pos_fs_eph_m))
                                     or (failsafes.arming_problem(meas.pos_w_m, tick.battery.remaining_frac)
                                         if failsafes is not None and tick.battery is not None else None),
                                     failsafes.battery_level if failsafes is not None else 0,
                                     navigator.last_gps if navigator is not None else None,
                                     est)
            if not link_ready:
                link_ready = True
                print(f"hexa-autopilot {sysid}: ground link ready (first state at t_sim = {tick.time_us / 1e6:.3f} s)",
                      file=log, flush=True)
        ticks += 1
    return ticks


__all__ = ["run_vehicle", "VehicleRunError", "drop_neighbour", "BUS_SEQ_NAME"]
