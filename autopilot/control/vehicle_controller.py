"""One vehicle's complete controller: outer BLF position loop -> eq. (25) -> generalised
attitude consensus -> event-triggered actuator update -> actuator values (pure).

Per tick k (docs/controller.md §5.5, §8, §12), with the vehicle's own reference
p_{i,d}(t) = y_d(t) + delta_i (§12.1):

  outer loop (every ``rates.outer_divisor`` ticks):
      per axis n: u_n = blf_step(...)                           eqs. (26)-(36)
      (U1, phi_d, theta_d) = eq. (25)(u1, u2, u3, psi_d)        y_{i,0} = (phi_d, theta_d, psi_d)
  inner loop (every ``rates.inner_divisor`` ticks), per channel q:
      e_{i,q}  = y_{i,q} - y_{i,0,q}                             own attitude tracking error
      z_{i,q1} = sum_m a_im (e_{i,q} - e_{m,q}) + b_i e_{i,q}    §5.1 (= eq. 7 if all y_{i,0} agree)
      omega    = attitude_channel_step(...)                     eqs. (10)-(15), (19)
      theta    = trigger(omega)                                 eq. (13), Table 1 strategies
      commit (aux system with the held / applied value)         §4, §10.2
  actuators:
      decoupled ("channel" plant): (u1, u2, u3) [N], then the held (theta_roll, theta_pitch,
                 theta_yaw) [rad/s^2]; the plant saturates them at u_N (eq. 6).
      cascade ("rotor" plant): (U1, J sat(theta)) -> mixer (§10.2) -> six rotor commands in
                 [0, 1]; the mixer's applied wrench is fed back to the auxiliary system.

Neighbour data: ``neighbours[j]`` is the latest ``NeighbourState`` received from in-neighbour
``cfg.in_neighbours[j]``, or None if nothing has arrived yet. A missing neighbour stands in with
the vehicle's own values (e_m = e_i, y_m = y_i), so its edge contributes nothing to z1 until its
first message (the delivery rule of the runner and the SITL: data published at tick k is used
from tick k+1).

Frames: world W z-up, body FLU (docs/controller.md §1.1); x_{i,q2} is the body rate (§13.2 choice).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

from autopilot.control.attitude_consensus import (AttitudeChannelState, attitude_channel_commit,
                                               attitude_channel_step)
from autopilot.control.mixer import Mixer, mix
from autopilot.control.outer_loop_stability import attitude_bandwidth_rps, critical_stiffness
from autopilot.params.vehicle_params import ControllerParams
from autopilot.control.position_blf import BlfState, blf_step
from autopilot.control.rbf import psi_from_sums
from autopilot.control.saturation import sat
from autopilot.control.thrust_attitude import thrust_attitude
from autopilot.control.trigger import TriggerParams, TriggerState, trigger_tick
from contracts.mission import Mission, MissionSample

# Per-tick NamedTuple construction via tuple.__new__: same object as Cls(...), without the
# generated __new__'s extra Python call (~120 ns each on CPython 3.11).
_new = tuple.__new__

MODES = ("decoupled", "cascade")


class NeighbourState(NamedTuple):
    """What a vehicle broadcasts to its out-neighbours (docs/controller.md §5.1).

    sysid:     sender's MAVLink system id
    seq:       sender's publication counter (1 = first message)
    time_us:   sender's sim time at publication [us]
    error_rad: e_m = y_m - y_{m,0}, its attitude tracking error per channel [rad]
    angle_rad: y_m, its attitude angles (input of Psi_{i,q1}, docs/controller.md §2) [rad]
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
    dt_s:           physics step [s]
    mixer:          rotor allocation (cascade mode only)
    exchange_steps: physics steps per call of ``vehicle_step`` (the lockstep exchange period
                    / dt_s); every loop's divisor must be a whole multiple of it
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
    exchange_steps: int = 1
    # derived at construction (per-tick constants; dataclasses.replace recomputes them)
    offset_m: tuple[float, float, float] = field(init=False)  # delta_i = mission.offset(instance) [m]
    gain_sum: float = field(init=False)                        # d̄_i + b_i [-]
    dt_outer_s: float = field(init=False)                      # outer-loop step [s]
    dt_inner_s: float = field(init=False)                      # inner-loop step [s]
    triggers: tuple[TriggerParams, TriggerParams, TriggerParams] = field(init=False)  # roll, pitch, yaw

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.mode == "cascade" and self.mixer is None:
            raise ValueError("cascade mode needs the airframe's mixer")
        if self.leader_gain + sum(self.weights) <= 0.0:
            raise ValueError(f"vehicle {self.instance + 1} has neither a leader gain nor in-neighbours")
        rates = self.params.rates
        k = self.exchange_steps
        if not (isinstance(k, int) and k >= 1) or rates.inner_divisor % k or rates.outer_divisor % k:
            raise ValueError(f"vehicle {self.instance + 1}: its loops run every {rates.inner_divisor} (attitude) and "
                             f"{rates.outer_divisor} (position) physics steps, not whole multiples of the "
                             f"{k}-step exchange period")
        object.__setattr__(self, "offset_m", self.mission.offset(self.instance))
        object.__setattr__(self, "gain_sum", self.leader_gain + sum(self.weights))
        object.__setattr__(self, "dt_outer_s", rates.outer_divisor * self.dt_s)
        object.__setattr__(self, "dt_inner_s", rates.inner_divisor * self.dt_s)
        if any(a.xi_bound for a in self.params.position):  # the bounded barrier gain (position_blf.py)
            bandwidth = attitude_bandwidth_rps(self.params.attitude)
            springs = _spring_caps(self.params)
            position = tuple(dataclasses.replace(a, stiffness_max=_stiffness_budget(a.c2, self.dt_outer_s, bandwidth),
                                                 spring_max_mps2=springs[n]) if a.xi_bound else a
                             for n, a in enumerate(self.params.position))
            object.__setattr__(self, "params", dataclasses.replace(self.params, position=position))
        object.__setattr__(self, "triggers", (self.params.trigger, self.params.trigger, self.params.trigger_yaw))


def _stiffness_budget(c2: float, dt_outer_s: float, bandwidth_rps: float) -> float:
    """K_crit of the axis (outer_loop_stability.py); a loop the model finds unstable even without
    stiffness (gains a user set) gets a budget of ~0, i.e. no barrier term, rather than a crash
    mid-flight on PARAM_SET."""
    try:
        return critical_stiffness(c2, dt_outer_s, bandwidth_rps)
    except ValueError:
        return 1e-9


def _spring_caps(params: ControllerParams) -> tuple[float, float, float]:
    """Half the acceleration the limits of eq. (25) leave per axis [m/s²] (0 = no cap): x, y
    g tan(tilt max); z the smaller of (T_max - m g)/m and (m g - T_min)/m."""
    lim, veh = params.limits, params.vehicle
    g, m = veh.gravity_mps2, veh.mass_kg
    horizontal = 0.5 * g * math.tan(lim.tilt_max_rad) if 0.0 < lim.tilt_max_rad < 0.5 * math.pi else 0.0
    up = lim.thrust_max_n / m - g if lim.thrust_max_n > 0.0 else 0.0
    down = g - lim.thrust_min_n / m if lim.thrust_min_n > 0.0 else 0.0
    vertical = 0.5 * min(up, down) if up > 0.0 and down > 0.0 else 0.0
    return horizontal, horizontal, vertical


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


def _outer(cfg: VehicleControllerConfig, sp: tuple[BlfState, BlfState, BlfState], meas: Measurement,
           ref: MissionSample, dt_s: float) -> tuple[OuterHold, tuple[BlfState, BlfState, BlfState]]:
    """Three BLF axes (eqs. 26-36) and eq. (25) at one outer-loop sample."""
    p = cfg.params
    off = cfg.offset_m
    m = p.vehicle.mass_kg
    pos, vel = meas.pos_w_m, meas.vel_w_mps
    yd, vd, ad, mg = ref.pos_m, ref.vel_mps, ref.acc_mps2, ref.margins
    pp = p.position
    ox, bx = blf_step(pp[0], sp[0], pos[0] - off[0], vel[0], yd[0], vd[0], ad[0], mg[0], m, dt_s)
    oy, by = blf_step(pp[1], sp[1], pos[1] - off[1], vel[1], yd[1], vd[1], ad[1], mg[1], m, dt_s)
    oz, bz = blf_step(pp[2], sp[2], pos[2] - off[2], vel[2], yd[2], vd[2], ad[2], mg[2], m, dt_s)
    yaw_d = ref.yaw_rad
    ux, uy, uz = ox[0], oy[0], oz[0]  # BlfOutput.u_n
    thrust, roll_d, pitch_d, _ = thrust_attitude(ux, uy, uz, yaw_d, m, p.vehicle.gravity_mps2, p.limits)
    hold = _new(OuterHold, ((ux, uy, uz), thrust, (roll_d, pitch_d, yaw_d),
                            (ox.s1_m, oy.s1_m, oz.s1_m), (ox.margin_frac, oy.margin_frac, oz.margin_frac),
                            (ox.barrier_violated, oy.barrier_violated, oz.barrier_violated)))
    return hold, (bx, by, bz)


def _wrap_pi(a: float) -> float:
    """Angle difference wrapped to [-pi, pi) (yaw errors across +-pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


_NOT_FIRED = (False, False, False)


def vehicle_step(cfg: VehicleControllerConfig, st: VehicleControllerState, meas: Measurement,
                 ref: MissionSample, neighbours: Sequence[NeighbourState | None]
                 ) -> tuple[VehicleControllerOutput, VehicleControllerState]:
    """One exchange of the vehicle's controller (``cfg.exchange_steps`` physics steps, the
    command held over them); ``ref = mission.sample(t)`` at mission time t of its first step."""
    p = cfg.params
    k, position, attitude, trigger, outer, _, actuators = st
    rates = p.rates
    if outer is None or k % rates.outer_divisor == 0:
        outer, position = _outer(cfg, position, meas, ref, cfg.dt_outer_s)
    att_ref = outer.att_ref_rad
    y = meas.euler_rad
    e_own = (y[0] - att_ref[0], y[1] - att_ref[1], _wrap_pi(y[2] - att_ref[2]))
    if k % rates.inner_divisor != 0:
        new = VehicleControllerState(k + cfg.exchange_steps, position, attitude, trigger, outer, _NOT_FIRED,
                                     actuators)
        return (VehicleControllerOutput(actuators, att_ref, e_own, (trigger[0].held, trigger[1].held, trigger[2].held),
                                        _NOT_FIRED, outer.thrust_n, outer.s1_m, outer.margin_frac, outer.barrier), new)
    dt_in = cfg.dt_inner_s
    b_i = cfg.leader_gain
    gain_sum = cfg.gain_sum
    weights = cfg.weights
    trig_ps = cfg.triggers
    att_p = p.attitude
    omega_b = meas.omega_b_rps
    # in-neighbours that have published, as (a_im, e_m, y_m); a silent one contributes nothing
    # to z1 and stands in with y_i in Psi1 (module docstring)
    heard = [(a, nb.error_rad, nb.angle_rad) if nb is not None else None for a, nb in zip(weights, neighbours)]
    with_ref = b_i > 0.0
    n_psi = 1 + len(heard) + with_ref  # |Z_{i,q1}| (docs/controller.md §2)
    held = [0.0, 0.0, 0.0]
    fired = [False, False, False]
    pendings = [None, None, None]
    new_trig = [None, None, None]
    for q in range(3):
        e_i = e_own[q]
        y_i = y[q]
        z1 = b_i * e_i
        # Psi1 = Psi(Z), Z = [y_i, y_m per in-neighbour, y_{i,0} if b_i > 0] (docs/controller.md §2), from the sums
        # S1 = sum Z, S2 = sum Z^2 accumulated in the order of rbf.psi (bit-identical to psi(Z))
        s1 = y_i
        s2 = y_i * y_i
        for h in heard:
            if h is None:
                s1 += y_i
                s2 += y_i * y_i
            else:
                z1 += h[0] * (e_i - h[1][q])
                y_m = h[2][q]
                s1 += y_m
                s2 += y_m * y_m
        if with_ref:
            r_q = att_ref[q]
            s1 += r_q
            s2 += r_q * r_q
        ap_q = att_p[q]
        psi1 = psi_from_sums(ap_q.rbf, n_psi, s1, s2)
        out = attitude_channel_step(ap_q, attitude[q], z1, psi1, y_i, omega_b[q], gain_sum, dt_in, att_ref[q])
        held[q], fired[q], new_trig[q] = trigger_tick(trig_ps[q], trigger[q], out.omega)
        pendings[q] = out.pending
    if cfg.mode == "decoupled":
        u = outer.u_w_n
        actuators = (u[0], u[1], u[2], held[0], held[1], held[2])
        applied = held
    else:
        J = p.vehicle.inertia_kgm2
        ap = att_p
        mo = mix(cfg.mixer, outer.thrust_n, J[0] * sat(held[0], ap[0].u_n), J[1] * sat(held[1], ap[1].u_n),
                 J[2] * sat(held[2], ap[2].u_n))
        actuators = mo.command
        # §10.2: the aux system sees the applied channel input when rotor limits bind.
        applied = [held[q] if abs(mo.applied[q + 1] - J[q] * sat(held[q], ap[q].u_n)) <= 1e-12 * (1.0 + abs(held[q]))
                   else mo.applied[q + 1] / J[q] for q in range(3)]
    attitude = (attitude_channel_commit(att_p[0], pendings[0], applied[0], dt_in),
                attitude_channel_commit(att_p[1], pendings[1], applied[1], dt_in),
                attitude_channel_commit(att_p[2], pendings[2], applied[2], dt_in))
    fired_t = (fired[0], fired[1], fired[2])
    new = _new(VehicleControllerState, (k + cfg.exchange_steps, position, attitude,
                                        (new_trig[0], new_trig[1], new_trig[2]),
                                        outer, fired_t, actuators))
    return (_new(VehicleControllerOutput, (actuators, att_ref, e_own, (held[0], held[1], held[2]), fired_t,
                                           outer.thrust_n, outer.s1_m, outer.margin_frac, outer.barrier)), new)


#: what an idle (disarmed, not started) vehicle outputs: rotors stopped / channel inputs zero
IDLE_OUTPUT = VehicleControllerOutput((0.0,) * 6, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                      (False, False, False), 0.0, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0),
                                      (False, False, False))

