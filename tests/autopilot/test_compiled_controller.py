"""CompiledController (autopilot/control/compiled_controller.py) against the reference vehicle_step,
bit for bit.

Inputs are recorded by flying short closed loops with the reference (the plant, wind and noise
of simulator.plant_factory.FleetSimulation; the wire's float32 rounding and the one-exchange
neighbour delay of fleet/in_process.py): the paper's decoupled scenario under the three trigger
strategies (one with an outer loop every 5 ticks, one with neighbour messages dropped at
random), the cascade on the rigid hexa (flight preset: tilt cone, thrust limits, bounded
barrier gain) at its 2-step exchange and at a 1-step exchange (the attitude loop then runs
every other call), and the fleet flight's vehicles started on the ground under their helix
(rotor saturation, barrier violations). The recorded inputs are then replayed through
CompiledController, through its kernel's uncompiled source, and through config changes.
"""
from __future__ import annotations

import dataclasses
import math
import os
import random
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from autopilot.control import compiled_kernel as K
from autopilot.control.compiled_controller import CompiledController, warm
from autopilot.params.vehicle_params import with_param
from autopilot.control.vehicle_controller import (Measurement, NeighbourState, _wrap_pi, event_counts,
                                               initial_state, vehicle_step)
from autopilot.vehicle_setup import build_vehicle, scenario_graph
from contracts.mission import mission_time_s
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from fleet.state_feed import load_on_state_feed
from simulator.plant_factory import FleetSimulation

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"

# name: (scenario file, strategy, seconds, parameter overrides, exchange steps (None: the
# scenario's), probability that a neighbour's message is withheld at an exchange)
SCENARIOS = {
    "paper-relative": ("paper_scenario.yaml", "relative", 1.0, {}, None, 0.0),
    "paper-fixed-outer5": ("paper_scenario.yaml", "fixed", 0.6, {"RATE_OUTER_DIV": 5.0}, None, 0.0),
    "noise-switching-drops": ("paper_scenario_noise.yaml", "switching", 0.6, {}, None, 0.3),
    "helix-cascade": ("flight_helix.yaml", "relative", 1.0, {}, None, 0.0),
    "helix-cascade-1step": ("flight_helix.yaml", "switching", 0.4, {}, 1, 0.0),
    "ground-start-cascade": ("fleet_flight.yaml", "fixed", 0.8, {}, None, 0.1),
}


@dataclasses.dataclass
class Recording:
    cfgs: list          # VehicleControllerConfig per vehicle
    inputs: list        # per vehicle: [(meas, ref, neighbours)]
    outputs: list       # per vehicle: [VehicleControllerOutput] of the reference
    states: list        # per vehicle: the reference's final state


def record(name: str) -> Recording:
    """Fly the scenario closed loop with the reference controller, recording every call."""
    path, strategy, seconds, overrides, steps, p_drop = SCENARIOS[name]
    sc = load_scenario(MISSIONS / "scenarios" / path)
    if sc.fleet.sensors.raw:   # the recorder sends the state plus noise: fleet_flight.yaml on the state feed
        sc = load_on_state_feed(MISSIONS / "scenarios" / path)
    mission = load_mission(sc.mission_path)
    graph = scenario_graph(sc)
    n = sc.fleet.n_vehicles
    cfgs = [build_vehicle(sc, mission, i, strategy, overrides, graph) for i in range(n)]
    if steps is not None:
        cfgs = [dataclasses.replace(c, exchange_steps=steps) for c in cfgs]
    k_steps = cfgs[0].exchange_steps
    sim = FleetSimulation(sc.fleet, np.random.default_rng(sc.fleet.seed))
    drops = random.Random(7)
    states = [initial_state() for _ in range(n)]
    published: list = [None] * n
    rec = Recording(cfgs, [[] for _ in range(n)], [[] for _ in range(n)], [])
    for x in range(int(round(seconds / (k_steps * sc.fleet.dt_s)))):
        true = sim.true_state()
        noisy = sim.noise.apply(true)
        rows = np.concatenate([noisy.pos_w_m, noisy.vel_w_mps, noisy.euler_rad, noisy.omega_b_rps],
                              axis=1).astype(np.float32).tolist()
        ref = mission.sample(mission_time_s(true.time_us))
        inbox = list(published)
        acts = []
        for i in range(n):
            r = rows[i]
            meas = Measurement((r[0], r[1], r[2]), (r[3], r[4], r[5]), (r[6], r[7], r[8]), (r[9], r[10], r[11]))
            nbrs = tuple(None if p_drop and drops.random() < p_drop else inbox[m] for m in cfgs[i].in_neighbours)
            out, states[i] = vehicle_step(cfgs[i], states[i], meas, ref, nbrs)
            rec.inputs[i].append((meas, ref, nbrs))
            rec.outputs[i].append(out)
            acts.append(out.actuators)
            published[i] = NeighbourState(i + 1, x + 1, true.time_us, out.att_error_rad, meas.euler_rad)
        act = np.array(acts, dtype=np.float32).astype(np.float64)
        for _ in range(k_steps):
            sim.step(act)
    rec.states = states
    return rec


_RECORDINGS: dict[str, Recording] = {}


def recording(name: str) -> Recording:
    if name not in _RECORDINGS:
        _RECORDINGS[name] = record(name)
    return _RECORDINGS[name]


def bits(v) -> list:
    """A value flattened to (type, exact bits) items: floats by their IEEE bytes (-0.0 != 0.0,
    NaN == NaN), bools and ints as themselves with their exact type."""
    if isinstance(v, tuple):
        return [("(", len(v))] + [b for x in v for b in bits(x)]
    if type(v) is float:
        return [("f", struct.pack("<d", v))]
    return [(type(v).__name__, v)]


def assert_same(a, b, where: str) -> None:
    ba, bb = bits(a), bits(b)
    assert ba == bb, f"{where}:\n  reference {a}\n  compiled  {b}"


def replay(ctl: CompiledController, inputs: list) -> list:
    return [ctl.step(meas, ref, nbrs) for meas, ref, nbrs in inputs]


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm()


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_replay_is_bit_identical_to_vehicle_step(name):
    rec = recording(name)
    for i, cfg in enumerate(rec.cfgs):
        ctl = CompiledController(cfg)
        for t, ((meas, ref, nbrs), want) in enumerate(zip(rec.inputs[i], rec.outputs[i])):
            assert_same(want, ctl.step(meas, ref, nbrs), f"{name} vehicle {i + 1} call {t}")
        assert ctl.event_counts() == event_counts(rec.states[i])
        assert_same(rec.states[i], ctl.state(), f"{name} vehicle {i + 1} final state")


def test_recordings_cover_the_paths():
    """The scenarios reach what the kernel transcribes: both modes, all strategies, neighbours
    missing and present, held outer loop and attitude loop, rotor saturation, a violated barrier."""
    seen = {"decoupled": False, "cascade": False, "saturated": False, "barrier": False, "missing": False,
            "present": False, "inner-skipped": False, "outer-held": False}
    strategies = set()
    for name in SCENARIOS:
        rec = recording(name)
        for i, cfg in enumerate(rec.cfgs):
            seen[cfg.mode] = True
            strategies.add(cfg.params.trigger.strategy)
            rates = cfg.params.rates
            seen["inner-skipped"] |= rates.inner_divisor > cfg.exchange_steps
            seen["outer-held"] |= rates.outer_divisor > cfg.exchange_steps
            for (_, _, nbrs), out in zip(rec.inputs[i], rec.outputs[i]):
                seen["missing"] |= any(nb is None for nb in nbrs)
                seen["present"] |= any(nb is not None for nb in nbrs)
                seen["barrier"] |= any(out.barrier)
                if cfg.mode == "cascade":
                    seen["saturated"] |= any(c in (0.0, 1.0) for c in out.actuators)
    assert all(seen.values()), seen
    assert strategies == {"fixed", "switching", "relative"}


@pytest.mark.parametrize("name", ["paper-relative", "noise-switching-drops", "helix-cascade-1step",
                                  "ground-start-cascade"])
def test_uncompiled_kernel_source_gives_the_same_bits(name):
    """The kernel's source run by the interpreter (python_kernel) == the compiled kernel."""
    rec = recording(name)
    pure = K.python_kernel()
    for i in (0, len(rec.cfgs) - 1):
        compiled = CompiledController(rec.cfgs[i])
        interpreted = CompiledController(rec.cfgs[i])
        interpreted._kernel = pure
        for t, (meas, ref, nbrs) in enumerate(rec.inputs[i][:150]):
            assert_same(compiled.step(meas, ref, nbrs), interpreted.step(meas, ref, nbrs),
                        f"{name} vehicle {i + 1} call {t}")
        assert_same(compiled.state(), interpreted.state(), f"{name} vehicle {i + 1} state")


def _lockstep(cfg_at, inputs: list, reset_at: int | None = None) -> None:
    """Reference and compiled controller fed the same inputs, with ``cfg_at(t)`` the
    configuration of call t (assigned to the compiled controller when it changes) and its
    neighbour list cut to the configuration's in-neighbours."""
    cfg = cfg_at(0)
    ctl = CompiledController(cfg)
    st = initial_state()
    for t, (meas, ref, nbrs) in enumerate(inputs):
        new = cfg_at(t)
        if new is not cfg:
            cfg = new
            ctl.cfg = new
        if t == reset_at:
            ctl.reset()
            st = initial_state()
        nb = nbrs[:len(cfg.in_neighbours)]
        out, st = vehicle_step(cfg, st, meas, ref, nb)
        assert_same(out, ctl.step(meas, ref, nb), f"call {t}")
    assert_same(st, ctl.state(), "final state")
    assert ctl.event_counts() == event_counts(st)


def test_parameter_change_keeps_the_state():
    rec = recording("paper-relative")
    base = rec.cfgs[3]
    gains = dataclasses.replace(base, params=with_param(base.params, "ATT_C1_R", 3.0))
    lam = dataclasses.replace(gains, params=with_param(gains.params, "TRIG_LAMBDA", 0.5))
    _lockstep(lambda t: base if t < 200 else (gains if t < 400 else lam), rec.inputs[3])


def test_lost_neighbour_and_new_leader_gain_keep_the_state():
    rec = recording("noise-switching-drops")
    base = rec.cfgs[3]  # vehicle 4: in-neighbours 1 and 3
    assert len(base.in_neighbours) == 2
    lost = dataclasses.replace(base, in_neighbours=base.in_neighbours[:1], weights=base.weights[:1])
    led = dataclasses.replace(lost, leader_gain=0.5)
    _lockstep(lambda t: base if t < 150 else (lost if t < 300 else led), rec.inputs[3])


def test_cascade_parameter_change_and_reset():
    rec = recording("ground-start-cascade")
    base = rec.cfgs[1]
    tilt = dataclasses.replace(base, params=with_param(base.params, "LIM_TILT_RAD", 0.3))
    box = dataclasses.replace(tilt, params=with_param(tilt.params, "LIM_TILT_MODE", 0.0))
    _lockstep(lambda t: base if t < 100 else (tilt if t < 200 else box), rec.inputs[1], reset_at=300)


def test_changing_the_differentiator_in_flight_raises_as_the_reference_does():
    """POS_DIFF toggled with the BLF state of the other differentiator: the reference raises
    (its BlfState holds the other estimator's state); so does the compiled controller, and
    its state is untouched."""
    rec = recording("paper-relative")
    base = rec.cfgs[0]
    dsc = dataclasses.replace(base, params=with_param(base.params, "POS_DIFF", 1.0))
    st = initial_state()
    ctl = CompiledController(base)
    inputs = rec.inputs[0]
    for meas, ref, nbrs in inputs[:20]:
        _, st = vehicle_step(base, st, meas, ref, nbrs)
        ctl.step(meas, ref, nbrs)
    meas, ref, nbrs = inputs[20]
    with pytest.raises(AttributeError):
        vehicle_step(dsc, st, meas, ref, nbrs)
    ctl.cfg = dsc
    with pytest.raises(AttributeError):
        ctl.step(meas, ref, nbrs)
    assert_same(st, ctl.state(), "state after the refused step")
    ctl.cfg = base
    for meas, ref, nbrs in inputs[20:40]:
        out, st = vehicle_step(base, st, meas, ref, nbrs)
        assert_same(out, ctl.step(meas, ref, nbrs), "after the refused step")
    dsc_from_start = CompiledController(dsc)  # a DSC run from the start: no error, same bits
    st = initial_state()
    for meas, ref, nbrs in inputs[:40]:
        out, st = vehicle_step(dsc, st, meas, ref, nbrs)
        assert_same(out, dsc_from_start.step(meas, ref, nbrs), "DSC")


def test_neighbour_list_longer_or_shorter_than_the_weights():
    """As the reference's zip(weights, neighbours): the shorter of the two counts."""
    rec = recording("paper-relative")
    cfg = rec.cfgs[3]
    for cut in (lambda nb: nb[:1], lambda nb: nb + nb, lambda nb: ()):
        st = initial_state()
        ctl = CompiledController(cfg)
        for meas, ref, nbrs in rec.inputs[3][:60]:
            out, st = vehicle_step(cfg, st, meas, ref, cut(nbrs))
            assert_same(out, ctl.step(meas, ref, cut(nbrs)), "neighbour count")


def _fuzzed(inputs: list, seed: int) -> list:
    """Recorded inputs pushed far from the reference: positions off by metres (the tilt cone
    and the thrust limits bind, barriers are crossed), yaw over several turns (the wrap),
    rates and neighbour angles scattered, neighbours withheld at random."""
    rng = random.Random(seed)
    out = []
    for meas, ref, nbrs in inputs:
        pos = tuple(p + rng.uniform(-4.0, 4.0) for p in meas.pos_w_m)
        vel = tuple(v + rng.gauss(0.0, 2.0) for v in meas.vel_w_mps)
        eul = (meas.euler_rad[0] + rng.gauss(0.0, 0.3), meas.euler_rad[1] + rng.gauss(0.0, 0.3),
               rng.uniform(-4.0 * math.pi, 4.0 * math.pi))
        om = tuple(w + rng.gauss(0.0, 3.0) for w in meas.omega_b_rps)
        ref = ref._replace(yaw_rad=rng.uniform(-math.pi, math.pi))
        nbrs = tuple(None if nb is None or rng.random() < 0.2 else
                     nb._replace(angle_rad=tuple(a + rng.gauss(0.0, 1.0) for a in nb.angle_rad)) for nb in nbrs)
        out.append((Measurement(pos, vel, eul, om), ref, nbrs))
    return out


@pytest.mark.parametrize("name", ["paper-relative", "helix-cascade"])
def test_fuzzed_inputs_far_from_the_reference(name):
    """Outer loop at every attitude sample, inputs scattered (``_fuzzed``): every libm call
    and limit branch is hit thousands of times, so a 1-ulp stand-in shows."""
    rec = recording(name)
    i = len(rec.cfgs) - 1
    cfg = rec.cfgs[i]
    inner = cfg.params.rates.inner_divisor
    cfg = dataclasses.replace(cfg, params=with_param(cfg.params, "RATE_OUTER_DIV", float(inner)))
    inputs = _fuzzed(rec.inputs[i], 11)
    _lockstep(lambda t: cfg, inputs)


def test_hypot_and_wrap_are_cpythons():
    """The two stand-ins for CPython's own float code: math.hypot (not libm's) and float %."""
    rng = np.random.default_rng(3)
    for scale in (1e-300, 1e-3, 1.0, 40.0, 1e300):
        x = (rng.standard_normal(20000) * scale).tolist()
        y = (rng.standard_normal(20000) * scale * rng.choice([1e-9, 1.0, 1e6], 20000)).tolist()
        for a, b in zip(x, y):
            want = struct.pack("<d", math.hypot(a, b))
            assert struct.pack("<d", K._hypot2(a, b)) == want, (a, b)
            assert struct.pack("<d", K._hypot2.py_func(a, b)) == want, (a, b)
    edge = [math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 0.0, -0.0, 1e-300, 2 * math.pi, 7.0, -7.0, 1e17, math.nan]
    for a in edge + (rng.standard_normal(20000) * 10).tolist():
        want = struct.pack("<d", _wrap_pi(a))
        assert struct.pack("<d", K._wrap_pi(a)) == want and struct.pack("<d", K._wrap_pi.py_func(a)) == want, a


def test_warm_writes_the_cache_a_second_interpreter_loads(tmp_path):
    """warm() in a fresh interpreter with an empty cache compiles and writes numba's cache; the
    next interpreter loads it without compiling (what a fork server relies on)."""
    code = textwrap.dedent("""
        import time
        from autopilot.control import compiled_kernel as K
        from autopilot.control.compiled_controller import warm
        t0 = time.perf_counter()
        warm()
        s = K.step_kernel.stats
        print(sum(s.cache_hits.values()), sum(s.cache_misses.values()), round(time.perf_counter() - t0, 2))
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT,
                           timeout=300) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr
    (hits0, misses0, _), (hits1, misses1, _) = (r.stdout.split() for r in runs)
    assert (int(hits0), int(misses0)) == (0, 1)
    assert (int(hits1), int(misses1)) == (1, 0)
    assert any(tmp_path.rglob("*.nbi"))


def test_setting_the_same_configuration_keeps_its_flattened_arrays():
    """The flight loop hands the controller its configuration every exchange: the same object
    keeps the arrays it was flattened into; a changed one is flattened anew."""
    sc = load_scenario(MISSIONS / "scenarios" / "paper_scenario.yaml")
    cfg = build_vehicle(sc, load_mission(sc.mission_path), 1)
    c = CompiledController(cfg)
    cf = c._cf
    c.cfg = cfg
    assert c._cf is cf
    c.cfg = dataclasses.replace(cfg, leader_gain=cfg.leader_gain + 1.0)
    assert c._cf is not cf and c.cfg.leader_gain == cfg.leader_gain + 1.0
