"""One vehicle's complete controller: outer BLF position loop -> eq. (25) -> generalised
attitude consensus -> event-triggered actuator update -> actuator values (pure).

Per tick k (controller-spec §2.10, §3, §9), with the vehicle's own reference
p_{i,d}(t) = y_d(t) + delta_i (§9 item 1):

  outer loop (every ``rates.outer_divisor`` ticks):
      per axis n: u_n = blf_step(...)                           eqs. (26)-(36)
      (U1, phi_d, theta_d) = eq. (25)(u1, u2, u3, psi_d)        y_{i,0} = (phi_d, theta_d, psi_d)
  inner loop (every ``rates.inner_divisor`` ticks), per channel q:
      e_{i,q}  = y_{i,q} - y_{i,0,q}                             own attitude tracking error
      z_{i,q1} = sum_m a_im (e_{i,q} - e_{m,q}) + b_i e_{i,q}    §9 item 2 (= eq. 7 if all y_{i,0} agree)
      omega    = attitude_channel_step(...)                     eqs. (10)-(15), (19)
      theta    = trigger(omega)                                 eq. (13), Table 1 strategies
      commit (aux system with the held / applied value)         §2.9, §1.6
  actuators:
      decoupled ("channel" plant): (u1, u2, u3) [N], then the held (theta_roll, theta_pitch,
                 theta_yaw) [rad/s^2]; the plant saturates them at u_N (eq. 6).
      cascade ("rotor" plant): (U1, J sat(theta)) -> mixer (§1.6) -> six rotor commands in
                 [0, 1]; the mixer's applied wrench is fed back to the auxiliary system.

Neighbour data: ``neighbours[j]`` is the latest ``NeighbourState`` received from in-neighbour
``cfg.in_neighbours[j]``, or None if nothing has arrived yet. A missing neighbour stands in with
the vehicle's own values (e_m = e_i, y_m = y_i), so its edge contributes nothing to z1 until its
first message (the delivery rule of the runner and the SITL: data published at tick k is used
from tick k+1).

Frames: world W z-up, body FLU (controller-spec §1.1); x_{i,q2} is the body rate (§5.2 choice).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

from autopilot.core.attitude_consensus import (AttitudeChannelState, attitude_channel_commit,
                                               attitude_channel_step)
from autopilot.core.mission import Mission, MissionSample
from autopilot.core.mixer import Mixer, mix
from autopilot.core.params import ControllerParams
from autopilot.core.position_blf import BlfState, blf_step
from autopilot.core.saturation import sat
from autopilot.core.thrust_attitude import thrust_attitude
from autopilot.core.trigger import TriggerState, trigger_tick

MODES = ("decoupled", "cascade")


class NeighbourState(NamedTuple):
    """What a vehicle broadcasts to its out-neighbours (spec §9 item 2).

    sysid:     sender's MAVLink system id
    seq:       sender's publication counter (1 = first message)
    time_us:   sender's sim time at publication [us]
    error_rad: e_m = y_m - y_{m,0}, its attitude tracking error per channel [rad]
    angle_rad: y_m, its attitude angles (input of Psi_{i,q1}, spec §4) [rad]
    """

    sysid: int
    seq: int
    time_us: int
    error_rad: tuple[float, float, float]
    angle_rad: tuple[float, float, float]


class Measurement(NamedTuple):
    """The vehicle's measured state in W / body FLU."""

    pos_w_m: tuple[float, float, float]
    vel_w_mps: tuple[float, float, float]
    euler_rad: tuple[float, float, float]
    omega_b_rps: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class VehicleControllerConfig:
    """Static configuration of one vehicle's controller.

    instance:       0-based vehicle index (sysid = instance + 1)
    mode:           "decoupled" (paper) or "cascade" (own attitude realises u_n)
    params:         validated controller parameters of this vehicle
    mission:        the helix and its envelope; offset = mission.offset(instance)
    leader_gain:    b_i
    in_neighbours:  indices m with a_im > 0, and their weights a_im
    dt_s:           physics tick [s]
    mixer:          rotor allocation (cascade mode only)
    """

    instance: int
    mode: str
    params: ControllerParams
    mission: Mission
    leader_gain: float
    in_neighbours: tuple[int, ...]
    weights: tuple[float, ...]
    dt_s: float
    mixer: Mixer | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.mode == "cascade" and self.mixer is None:
            raise ValueError("cascade mode needs the airframe's mixer")
        if self.leader_gain + sum(self.weights) <= 0.0:
            raise ValueError(f"vehicle {self.instance + 1} has neither a leader gain nor in-neighbours")

    @property
    def offset_m(self) -> tuple[float, float, float]:
        return self.mission.offset(self.instance)

    @property
    def gain_sum(self) -> float:
        """d̄_i + b_i."""
        return self.leader_gain + sum(self.weights)


class OuterHold(NamedTuple):
    """Outer-loop outputs held between outer-loop samples."""

    u_w_n: tuple[float, float, float]
    thrust_n: float
    att_ref_rad: tuple[float, float, float]
    s1_m: tuple[float, float, float]
    margin_frac: tuple[float, float, float]
    barrier: tuple[bool, bool, bool]


class VehicleControllerState(NamedTuple):
    tick: int
    position: tuple[BlfState, BlfState, BlfState]
    attitude: tuple[AttitudeChannelState, AttitudeChannelState, AttitudeChannelState]
    trigger: tuple[TriggerState, TriggerState, TriggerState]
    outer: OuterHold | None
    fired: tuple[bool, bool, bool]
    actuators: tuple[float, ...]


class VehicleControllerOutput(NamedTuple):
    """actuators: the 6 values sent to the plant (see module docstring);
    att_error_rad: e_i (what the vehicle broadcasts); fired: actuator events this tick."""

    actuators: tuple[float, ...]
    att_ref_rad: tuple[float, float, float]
    att_error_rad: tuple[float, float, float]
    held_cmd: tuple[float, float, float]
    fired: tuple[bool, bool, bool]
    thrust_n: float
    s1_m: tuple[float, float, float]
    margin_frac: tuple[float, float, float]
    barrier: tuple[bool, bool, bool]


def initial_state() -> VehicleControllerState:
    return VehicleControllerState(0, (BlfState(), BlfState(), BlfState()),
                                  (AttitudeChannelState(), AttitudeChannelState(), AttitudeChannelState()),
                                  (TriggerState(), TriggerState(), TriggerState()), None,
                                  (False, False, False), (0.0,) * 6)


def event_counts(state: VehicleControllerState) -> tuple[int, int, int]:
    """Actuator events per channel (roll, pitch, yaw) so far."""
    return tuple(t.events for t in state.trigger)  # type: ignore[return-value]


def _outer(cfg: VehicleControllerConfig, st: VehicleControllerState, meas: Measurement,
           ref: MissionSample, dt_s: float) -> tuple[OuterHold, tuple[BlfState, BlfState, BlfState]]:
    p = cfg.params
    off = cfg.offset_m
    m = p.vehicle.mass_kg
    pos, vel = meas.pos_w_m, meas.vel_w_mps
    yd, vd, ad, mg = ref.pos_m, ref.vel_mps, ref.acc_mps2, ref.margins
    pp, sp = p.position, st.position
    ox, bx = blf_step(pp[0], sp[0], pos[0] - off[0], vel[0], yd[0], vd[0], ad[0], mg[0], m, dt_s)
    oy, by = blf_step(pp[1], sp[1], pos[1] - off[1], vel[1], yd[1], vd[1], ad[1], mg[1], m, dt_s)
    oz, bz = blf_step(pp[2], sp[2], pos[2] - off[2], vel[2], yd[2], vd[2], ad[2], mg[2], m, dt_s)
    yaw_d = ref.yaw_rad
    ta = thrust_attitude(ox.u_n, oy.u_n, oz.u_n, yaw_d, m, p.vehicle.gravity_mps2, p.limits)
    hold = OuterHold((ox.u_n, oy.u_n, oz.u_n), ta.thrust_n, (ta.roll_d_rad, ta.pitch_d_rad, yaw_d),
                     (ox.s1_m, oy.s1_m, oz.s1_m), (ox.margin_frac, oy.margin_frac, oz.margin_frac),
                     (ox.barrier_violated, oy.barrier_violated, oz.barrier_violated))
    return hold, (bx, by, bz)


def _wrap_pi(a: float) -> float:
    """Angle difference wrapped to [-pi, pi) (yaw errors across +-pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def vehicle_step(cfg: VehicleControllerConfig, st: VehicleControllerState, meas: Measurement,
                 ref: MissionSample, neighbours: Sequence[NeighbourState | None]
                 ) -> tuple[VehicleControllerOutput, VehicleControllerState]:
    """One physics tick of the vehicle's controller; ``ref = mission.sample(t)`` at mission time t."""
    p = cfg.params
    k = st.tick
    dt = cfg.dt_s
    inner_div, outer_div = p.rates.inner_divisor, p.rates.outer_divisor
    position = st.position
    outer = st.outer
    if outer is None or k % outer_div == 0:
        outer, position = _outer(cfg, st, meas, ref, outer_div * dt)
    att_ref = outer.att_ref_rad
    y = meas.euler_rad
    e_own = (y[0] - att_ref[0], y[1] - att_ref[1], _wrap_pi(y[2] - att_ref[2]))
    if k % inner_div != 0:
        new = st._replace(tick=k + 1, position=position, outer=outer, fired=(False, False, False))
        return (VehicleControllerOutput(st.actuators, att_ref, e_own,
                                        tuple(t.held for t in st.trigger), new.fired,  # type: ignore[arg-type]
                                        outer.thrust_n, outer.s1_m, outer.margin_frac, outer.barrier), new)
    dt_in = inner_div * dt
    b_i = cfg.leader_gain
    gain_sum = cfg.gain_sum
    weights = cfg.weights
    trig_p = p.trigger
    held = [0.0, 0.0, 0.0]
    fired = [False, False, False]
    pendings = []
    new_trig = []
    for q in range(3):
        e_i = e_own[q]
        y_i = y[q]
        z1 = b_i * e_i
        psi_in = [y_i]
        for a, nb in zip(weights, neighbours):
            if nb is None:
                psi_in.append(y_i)
            else:
                z1 += a * (e_i - nb.error_rad[q])
                psi_in.append(nb.angle_rad[q])
        if b_i > 0.0:
            psi_in.append(att_ref[q])
        out = attitude_channel_step(p.attitude[q], st.attitude[q], z1, psi_in, y_i, meas.omega_b_rps[q],
                                    gain_sum, dt_in, att_ref[q])
        theta, f, ts = trigger_tick(trig_p, st.trigger[q], out.omega)
        held[q] = theta
        fired[q] = f
        pendings.append(out.pending)
        new_trig.append(ts)
    if cfg.mode == "decoupled":
        u = outer.u_w_n
        actuators = (u[0], u[1], u[2], held[0], held[1], held[2])
        applied = held
    else:
        J = p.vehicle.inertia_kgm2
        ap = p.attitude
        mo = mix(cfg.mixer, outer.thrust_n, J[0] * sat(held[0], ap[0].u_n), J[1] * sat(held[1], ap[1].u_n),
                 J[2] * sat(held[2], ap[2].u_n))
        actuators = mo.command
        # §1.6: the aux system sees the applied channel input when rotor limits bind.
        applied = [held[q] if abs(mo.applied[q + 1] - J[q] * sat(held[q], ap[q].u_n)) <= 1e-12 * (1.0 + abs(held[q]))
                   else mo.applied[q + 1] / J[q] for q in range(3)]
    attitude = tuple(attitude_channel_commit(p.attitude[q], pendings[q], applied[q], dt_in) for q in range(3))
    fired_t = (fired[0], fired[1], fired[2])
    new = VehicleControllerState(k + 1, position, attitude, (new_trig[0], new_trig[1], new_trig[2]),  # type: ignore[arg-type]
                                 outer, fired_t, actuators)
    return (VehicleControllerOutput(actuators, att_ref, e_own, (held[0], held[1], held[2]), fired_t,
                                    outer.thrust_n, outer.s1_m, outer.margin_frac, outer.barrier), new)
