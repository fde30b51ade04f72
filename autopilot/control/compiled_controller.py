"""``vehicle_step`` as one compiled call per exchange: ``CompiledController``.

The controller's state and constants live in flat numpy float64/int64 arrays held by the
object; each ``step`` packs the measurement, mission sample and neighbour states into one
preallocated input array, makes ONE call of the numba kernel (autopilot/control/compiled_kernel.py:
outer BLF loop with eq. 25, attitude consensus per channel with the RBF bound, SMD/DSC,
auxiliary system, triggers, mixer, commit) and unpacks the preallocated output array into the
reference's ``VehicleControllerOutput``. The result is bit for bit that of

    out, st = vehicle_step(cfg, st, meas, ref, neighbours)

(autopilot/control/vehicle_controller.py, the readable reference and test oracle) for the same
sequence of calls; tests/autopilot/test_compiled_controller.py replays recorded flights
through both.

``cfg`` may be replaced between steps (a parameter change, a lost neighbour, a new leader gain
or mission): the constants are flattened again and the state is kept, exactly as calling
``vehicle_step`` with the new configuration and the old state.

``warm()`` compiles the kernel, or loads it from numba's file cache (``cache=True``, in
``__pycache__`` next to the kernel or under NUMBA_CACHE_DIR): a fork server calls it once
before forking vehicles, so that no vehicle pays the compilation.
"""
from __future__ import annotations

import math
import struct
from typing import Sequence

import numpy as np

from autopilot.control import compiled_kernel as K
from autopilot.control.attitude_consensus import AttitudeChannelState
from autopilot.control.dsc import DscState
from autopilot.control.position_blf import BlfState
from autopilot.control.rbf import _B_SAFE, _EXP_SAFE, RbfBasis
from autopilot.control.smd import SmdState
from autopilot.control.trigger import TriggerState
from autopilot.control.vehicle_controller import (MODES, Measurement, NeighbourState, OuterHold,
                                               VehicleControllerConfig, VehicleControllerOutput,
                                               VehicleControllerState)
from contracts.mission import MissionSample

_new = tuple.__new__
_BOOL3 = tuple((bool(m & 1), bool(m & 2), bool(m & 4)) for m in range(8))
_OUT = struct.Struct(f"{K.OUT_SIZE}d")
_TILT_MODES = {"box": 0, "cone": 1}
_NOT_HEARD = (0.0,) * K.NB

# The kernel's one signature (C-contiguous arrays); warm() compiles exactly this one.
_F1 = "float64[::1]"
_I1 = "int64[::1]"
SIGNATURE = f"int64({_F1}, {_I1}, float64[:, ::1], {_F1}, {_I1}, {_F1}, {_F1}, int64)"


def warm() -> None:
    """Compile every jitted entry point (the kernel and the helpers it inlines), or load them
    from numba's file cache."""
    K.step_kernel.compile(SIGNATURE)


warm_up = warm  # the name autopilot/fork_server.py calls in every autopilot module that defines it


def _rbf_row(basis: RbfBasis, width: int) -> np.ndarray:
    row = np.zeros(width)
    gpow = basis._gpow
    row[K.RB_KA] = basis._ka
    row[K.RB_KB] = basis._kb
    row[K.RB_KG] = basis._kg
    row[K.RB_DEN] = basis._den
    row[K.RB_FAST] = 1.0 if basis._fast else 0.0
    row[K.RB_NODES] = basis.n_nodes
    row[K.RB_EXP_SAFE] = _EXP_SAFE
    row[K.RB_B_SAFE] = _B_SAFE
    row[K.RB_N_CACHED] = len(gpow)
    for n, g in enumerate(gpow):
        row[K.RB_GPOW + 3 * n:K.RB_GPOW + 3 * n + 3] = g
    c0 = K.RB_GPOW + 3 * len(gpow)
    row[c0:c0 + basis.n_nodes] = basis.centres
    return row


def flatten(cfg: VehicleControllerConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's constants (cf, ci, rb) of a configuration (layouts: compiled_kernel.py)."""
    p = cfg.params
    n_w = len(cfg.weights)
    cf = np.zeros(K.CF_WEIGHTS + n_w)
    ci = np.zeros(K.CI_SIZE, dtype=np.int64)
    cf[K.CF_DT_OUTER] = cfg.dt_outer_s
    cf[K.CF_DT_INNER] = cfg.dt_inner_s
    cf[K.CF_LEADER_GAIN] = cfg.leader_gain
    cf[K.CF_GAIN_SUM] = cfg.gain_sum
    veh = p.vehicle
    cf[K.CF_MASS] = veh.mass_kg
    cf[K.CF_GRAVITY] = veh.gravity_mps2
    cf[K.CF_J:K.CF_J + 3] = veh.inertia_kgm2
    cf[K.CF_OFFSET:K.CF_OFFSET + 3] = cfg.offset_m
    lim = p.limits
    cf[K.CF_FLOOR_FRAC] = lim.floor_frac
    cf[K.CF_TILT] = lim.tilt_max_rad
    cf[K.CF_TAN_TILT] = math.tan(lim.tilt_max_rad)  # as thrust_attitude computes it per call
    cf[K.CF_THR_MIN] = lim.thrust_min_n
    cf[K.CF_THR_MAX] = lim.thrust_max_n
    ci[K.CI_TILT_MODE] = _TILT_MODES.get(lim.tilt_mode, -1)
    for n, a in enumerate(p.position):
        b = K.CF_POS + K.PA * n
        cf[b:b + K.PA] = (a.c1, a.c2, a.r1, a.sigma1, a.r2, a.sigma2, a.rbar, a.sigmabar, a.varpi1, a.varpi2,
                          a.phi, a.smd.eps0, a.smd.eps1, a.dsc.tau_s, a.denom_min_m2, a.k_floor_m,
                          a.stiffness_max, a.spring_max_mps2)
        ci[K.CI_POS + 3 * n:K.CI_POS + 3 * n + 3] = (a.use_dsc, a.dsc_classic_s2, a.accel_ff)
    for q, a in enumerate(p.attitude):
        b = K.CF_ATT + K.AA * q
        cf[b:b + K.AA] = (a.c1, a.c2, a.r1, a.sigma1, a.r2, a.sigma2, a.r_bar, a.sigma_bar, a.varpi1, a.varpi2,
                          a.lam, a.mu_bar, a.eps0, a.eps1, a.u_n, a.ff_eps0, a.ff_eps1)
        ci[K.CI_ATT_FF + q] = a.ref_rate_feedforward
    for q, t in enumerate(cfg.triggers):
        b = K.CF_TRIG + K.TA * q
        cf[b:b + K.TA] = (t.lam, t.mu, t.m_fix, t.switch_level, t.m_sw)
        ci[K.CI_STRATEGY + q] = K.STRATEGY_CODES[t.strategy]
    if cfg.mode == "cascade":
        m = cfg.mixer
        cf[K.CF_MIX_INV:K.CF_MIX_INV + 24] = [x for row in m.inverse for x in row]
        cf[K.CF_MIX:K.CF_MIX + 24] = [x for row in m.mix for x in row]
        cf[K.CF_W_MIN:K.CF_W_MIN + 6] = m.w_min
        cf[K.CF_W_MAX:K.CF_W_MAX + 6] = m.w_max
        cf[K.CF_OM_MIN:K.CF_OM_MIN + 6] = m.omega_min_rps
        cf[K.CF_OM_MAX:K.CF_OM_MAX + 6] = m.omega_max_rps
        cf[K.CF_MIX_THR_MIN] = m.thrust_min_n
        cf[K.CF_MIX_THR_MAX] = m.thrust_max_n
    cf[K.CF_WEIGHTS:] = cfg.weights
    ci[K.CI_MODE] = MODES.index(cfg.mode)
    ci[K.CI_INNER_DIV] = p.rates.inner_divisor
    ci[K.CI_OUTER_DIV] = p.rates.outer_divisor
    ci[K.CI_EXCHANGE] = cfg.exchange_steps
    ci[K.CI_N_WEIGHTS] = n_w
    bases = [a.rbf for a in p.position] + [a.rbf for a in p.attitude]
    width = K.RB_GPOW + max(3 * len(b._gpow) + b.n_nodes for b in bases)
    rb = np.ascontiguousarray(np.stack([_rbf_row(b, width) for b in bases]))
    return cf, ci, rb


class CompiledController:
    """One vehicle's controller: ``vehicle_step`` with its state held, one kernel call per step
    (module docstring)."""

    __slots__ = ("_cfg", "_cf", "_ci", "_rb", "_sf", "_si", "_inp_buf", "_inp", "_out_buf", "_out",
                 "_n_w", "_in_structs", "_kernel")

    def __init__(self, cfg: VehicleControllerConfig) -> None:
        self._kernel = K.step_kernel
        self._sf = np.zeros(K.SF_SIZE)
        self._si = np.zeros(K.SI_SIZE, dtype=np.int64)
        self._out_buf = bytearray(_OUT.size)
        self._out = np.frombuffer(self._out_buf, dtype=np.float64)
        self._in_structs: dict[int, struct.Struct] = {}
        self.cfg = cfg

    # -- configuration --------------------------------------------------------------------
    @property
    def cfg(self) -> VehicleControllerConfig:
        return self._cfg

    @cfg.setter
    def cfg(self, cfg: VehicleControllerConfig) -> None:
        if cfg is getattr(self, "_cfg", None):
            return   # the same (immutable) configuration: already flattened (the flight loop sets it every tick)
        self._cf, self._ci, self._rb = flatten(cfg)
        self._n_w = len(cfg.weights)
        n_in = K.IN_NEIGHBOURS + K.NB * self._n_w
        self._inp_buf = bytearray(8 * n_in)
        self._inp = np.frombuffer(self._inp_buf, dtype=np.float64)
        self._cfg = cfg

    # -- state ----------------------------------------------------------------------------
    def reset(self) -> None:
        """The state of ``initial_state()``."""
        self._sf[:] = 0.0
        self._si[:] = 0

    def event_counts(self) -> tuple[int, int, int]:
        """Actuator events per channel (roll, pitch, yaw) so far."""
        e = self._si[K.SI_EVENTS:K.SI_EVENTS + 3].tolist()
        return e[0], e[1], e[2]

    def state(self) -> VehicleControllerState:
        """The state as the reference's ``VehicleControllerState`` (for checks and hand-over)."""
        sf, si = self._sf.tolist(), self._si.tolist()
        position = []
        for n in range(3):
            s = K.SF_POS + K.SP * n
            kind = si[K.SI_DIFF_KIND + n]
            diff = None if kind == 0 else (SmdState(sf[s + 3], sf[s + 4]) if kind == 1 else DscState(sf[s + 3]))
            position.append(BlfState(sf[s], sf[s + 1], sf[s + 2], diff))
        attitude = tuple(AttitudeChannelState(*sf[K.SF_ATT + K.SA * q:K.SF_ATT + K.SA * (q + 1)],
                                              bool(si[K.SI_STARTED + q])) for q in range(3))
        trigger = tuple(TriggerState(sf[K.SF_HELD + q], si[K.SI_EVENTS + q]) for q in range(3))
        outer = None
        if si[K.SI_OUTER_VALID]:
            outer = OuterHold(tuple(sf[K.SF_OUT_U:K.SF_OUT_U + 3]), sf[K.SF_OUT_THRUST],
                              tuple(sf[K.SF_OUT_ATT_REF:K.SF_OUT_ATT_REF + 3]), tuple(sf[K.SF_OUT_S1:K.SF_OUT_S1 + 3]),
                              tuple(sf[K.SF_OUT_MARGIN:K.SF_OUT_MARGIN + 3]),
                              tuple(v != 0.0 for v in sf[K.SF_OUT_BARRIER:K.SF_OUT_BARRIER + 3]))
        return VehicleControllerState(si[K.SI_TICK], tuple(position), attitude, trigger, outer,
                                      tuple(bool(si[K.SI_FIRED + q]) for q in range(3)),
                                      tuple(sf[K.SF_ACT:K.SF_ACT + 6]))

    # -- the exchange ---------------------------------------------------------------------
    def step(self, meas: Measurement, ref: MissionSample,
             neighbours: Sequence[NeighbourState | None]) -> VehicleControllerOutput:
        """One exchange; the same output as ``vehicle_step(cfg, st, meas, ref, neighbours)``."""
        pos, vel, eul, om = meas
        mg = ref.margins
        vals = [*pos, *vel, *eul, *om, *ref.pos_m, *ref.vel_mps, *ref.acc_mps2, ref.yaw_rad, *mg[0], *mg[1], *mg[2]]
        # as the reference's zip(weights, neighbours): the shorter of the two counts
        n_heard = len(neighbours)
        if n_heard > self._n_w:
            n_heard = self._n_w
        for j in range(n_heard):
            nb = neighbours[j]
            if nb is None:
                vals += _NOT_HEARD
            else:
                vals.append(1.0)
                vals += nb.error_rad
                vals += nb.angle_rad
        st = self._in_structs.get(n_heard)
        if st is None:
            st = self._in_structs[n_heard] = struct.Struct(f"{K.IN_NEIGHBOURS + K.NB * n_heard}d")
        st.pack_into(self._inp_buf, 0, *vals)
        code = self._kernel(self._cf, self._ci, self._rb, self._sf, self._si, self._inp, self._out, n_heard)
        if code:
            _raise(code)
        o = _OUT.unpack_from(self._out_buf)
        return _new(VehicleControllerOutput, (o[0:6], o[6:9], o[9:12], o[12:15], _BOOL3[int(o[K.OUT_FIRED])],
                                              o[K.OUT_THRUST], o[16:19], o[19:22], _BOOL3[int(o[K.OUT_BARRIER])]))


def _raise(code: int) -> None:
    """The exception the reference raises where the kernel stopped (state untouched)."""
    if code == K.ERR_SMD_STATE_ON_DSC:
        raise AttributeError("'SmdState' object has no attribute 'filtered' (POS_DIFF changed to DSC in flight: "
                             "the reference's BLF state holds an SMD state)")
    if code == K.ERR_DSC_STATE_ON_SMD:
        raise ValueError("not enough values to unpack (expected 2, got 1) (POS_DIFF changed to SMD in flight: "
                         "the reference's BLF state holds a DSC state)")
    raise RuntimeError(f"compiled controller kernel: unknown return code {code}")
