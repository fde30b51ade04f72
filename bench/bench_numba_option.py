"""What numba buys a single law of the controller core, and the boxing floor of jitting it all.

    .venv/bin/python bench/bench_numba_option.py

Measures, against the scalar-Python core:
  * a numba ``@njit(cache=True)`` port of ``position_blf.blf_step`` (SMD path; parameters as a
    plain tuple of floats, state as the BlfState/SmdState NamedTuples):
    cold-cache compile time, warm per-call time from Python (boxing included), agreement;
  * the call floor of an array-state port (state, measurement, sample, parameters as four
    float64 arrays updated in place) — a different state representation altogether;
  * the boxing floor of jitting the whole ``vehicle_step``: a jitted identity on a tuple shaped
    like one vehicle's controller state + inputs (3 x BlfState, 3 x 9-field channel states,
    3 x trigger states, measurement, mission sample, 2 neighbours), i.e. the cost paid per call
    before any arithmetic.
This file is a measurement spike, not a second implementation: nothing imports it.
Prints JSON.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

CHILD = r'''
import json, math, sys, time, timeit
t0 = time.perf_counter()
import numba
from numba import njit
t_import = time.perf_counter() - t0
from autopilot.control.position_blf import BlfAxisParams, BlfState, blf_step
from autopilot.control.smd import SmdState
from autopilot.control.rbf import PAPER_RBF as B

@njit(cache=True)
def psi_from_sums_nb(ka, kb, kg, n, s1, s2):
    a = ka * s2
    b = kb * s1
    g1 = math.exp(kg * n)
    g4 = g1 * g1
    g4 *= g4
    g9 = g4 * g4 * g1
    r = math.exp(b)
    ri = 1.0 / r
    r2 = r * r
    ri2 = ri * ri
    poly = 1.0 + g1 * (r + ri) + g4 * (r2 + ri2) + g9 * (r2 * r + ri2 * ri)
    return math.sqrt(math.exp(-a) * poly) + 1.0

@njit(cache=True)
def blf_step_nb(p, st, eta1, eta2, yd, yd_dot, margins, mass, dt):
    c1, c2, r1, sigma1, r2, sigma2, rbar, sigmabar, varpi1, varpi2, phi, eps0, eps1, dmin, kfl, ka_, kb_, kg_ = p
    theta1, theta2, d_hat, diff = st
    ka, kb, ka_dot, kb_dot = margins
    s1 = eta1 - yd
    k = kb if s1 > 0.0 else ka
    denom = k * k - s1 * s1
    violated = k <= 0.0 or abs(s1) >= k
    if denom < dmin:
        denom = dmin
    xi = 1.0 / denom
    ka_s = ka if ka > kfl else kfl
    kb_s = kb if kb > kfl else kfl
    margin_frac = min((kb - s1) / kb_s, (ka + s1) / ka_s)
    ra = ka_dot / ka_s
    rb = kb_dot / kb_s
    cbar = math.sqrt(rb * rb + ra * ra + phi)
    psi1 = psi_from_sums_nb(ka_, kb_, kg_, 1, eta1, eta1 * eta1)
    t1 = math.tanh(xi * s1 * psi1 / varpi1)
    a1 = yd_dot - (c1 + cbar) * s1 - theta1 * psi1 * t1
    zeta0, zeta1 = diff
    e = zeta0 - a1
    if e > 0.0:
        rate = zeta1 - eps0 * math.sqrt(e)
        zeta1 -= dt * eps1
    elif e < 0.0:
        rate = zeta1 + eps0 * math.sqrt(-e)
        zeta1 += dt * eps1
    else:
        rate = zeta1
    s2 = eta2 - a1
    psi2 = psi_from_sums_nb(ka_, kb_, kg_, 2, eta1 + eta2, eta1 * eta1 + eta2 * eta2)
    t2 = math.tanh(s2 * psi2 / varpi2)
    td = math.tanh(s2 / varpi2)
    u = -mass * (c2 * s2 + 0.5 * s2 - rate + d_hat * td + theta2 * psi2 * t2 + xi * s1)
    th1 = theta1 + dt * (r1 * xi * s1 * psi1 * t1 - sigma1 * theta1)
    dh = d_hat + dt * (rbar * s2 * td - sigmabar * d_hat)
    th2 = theta2 + dt * (r2 * s2 * psi2 * t2 - sigma2 * theta2)
    return ((u, s1, a1, s2, xi, cbar, rate, margin_frac, violated),
            BlfState(th1, th2, dh, SmdState(zeta0 + dt * rate, zeta1)))

@njit(cache=True)
def identity_nb(x):
    return x

@njit(cache=True)
def arrays_nb(state, meas, ref, params):
    state[0] += meas[0] + ref[0] + params[0]

bp = BlfAxisParams()
p = (bp.c1, bp.c2, bp.r1, bp.sigma1, bp.r2, bp.sigma2, bp.rbar, bp.sigmabar, bp.varpi1, bp.varpi2, bp.phi,
     bp.smd.eps0, bp.smd.eps1, bp.denom_min_m2, bp.k_floor_m, B._ka, B._kb, B._kg)
st = BlfState(0.01, 0.02, 0.03, SmdState(0.1, 0.01))
args = (0.1, 0.2, 0.11, 0.5, (0.5, 0.6, 0.1, 0.1), 2.0, 0.001)
t0 = time.perf_counter()
blf_step_nb(p, st, *args)
t_first = time.perf_counter() - t0
# agreement on seeded random inputs
import numpy as np
rng = np.random.default_rng(0)
worst = 0.0
identical = 0
N = 2000
for _ in range(N):
    e1, e2, yd, ydd = (float(v) for v in rng.normal(0, 0.3, 4))
    m = (0.5 + float(rng.random()), 0.5 + float(rng.random()), float(rng.normal()), float(rng.normal()))
    s = BlfState(*(float(v) for v in rng.normal(0, 0.1, 3)), SmdState(float(rng.normal()), float(rng.normal())))
    a, sa = blf_step(bp, s, e1, e2, yd, ydd, 0.0, m, 2.0, 0.001)
    b, sb = blf_step_nb(p, s, e1, e2, yd, ydd, m, 2.0, 0.001)
    va = list(a[:8]) + [sa.theta1, sa.theta2, sa.d_hat, sa.diff.zeta0, sa.diff.zeta1]
    vb = list(b[:8]) + [sb[0], sb[1], sb[2], sb[3][0], sb[3][1]]
    d = max(abs(x - y) / (1.0 + abs(x)) for x, y in zip(va, vb))
    worst = max(worst, d)
    identical += all(x == y for x, y in zip(va, vb))
g = dict(blf_step=blf_step, blf_step_nb=blf_step_nb, bp=bp, p=p, st=st, args=args, identity_nb=identity_nb)
n = 100000
t_py = min(timeit.repeat("blf_step(bp, st, 0.1, 0.2, 0.11, 0.5, 0.1, (0.5, 0.6, 0.1, 0.1), 2.0, 0.001)", globals=g, number=n, repeat=5)) / n
t_nb = min(timeit.repeat("blf_step_nb(p, st, *args)", globals=g, number=n, repeat=5)) / n
# boxing floor of a whole-vehicle_step port: state + inputs of one vehicle as nested tuples
blf = (0.1, 0.2, 0.3, (0.4, 0.5))
ch = (0.1,) * 8 + (True,)
tr = (0.1, 3)
state = (7, (blf, blf, blf), (ch, ch, ch), (tr, tr, tr), (0.0,) * 6)
meas = ((0.1, 0.2, 0.3),) * 4
ref = (0.1, (0.1, 0.2, 0.3), (0.1, 0.2, 0.3), (0.1, 0.2, 0.3), 0.4, ((0.1, 0.2, 0.3, 0.4),) * 3)
nbrs = ((2, 5, 1000, (0.1, 0.2, 0.3), (0.1, 0.2, 0.3)),) * 2
whole = (state, meas, ref, nbrs)
identity_nb(whole)
g["whole"] = whole
t_box = min(timeit.repeat("identity_nb(whole)", globals=g, number=20000, repeat=5)) / 20000
arrs = (np.zeros(60), np.zeros(12), np.zeros(20), np.zeros(80))
arrays_nb(*arrs)
g.update(arrays_nb=arrays_nb, arrs=arrs)
t_arr = min(timeit.repeat("arrays_nb(*arrs)", globals=g, number=100000, repeat=5)) / 100000
print(json.dumps({"numba": numba.__version__, "import_numba_s": round(t_import, 3),
                  "blf_step_first_call_s": round(t_first, 3),
                  "blf_step_python_us": round(t_py * 1e6, 3), "blf_step_numba_us": round(t_nb * 1e6, 3),
                  "agreement_max_rel_diff": worst, "agreement_bit_identical_fraction": identical / N,
                  "vehicle_state_boxing_roundtrip_us": round(t_box * 1e6, 2),
                  "four_float64_array_args_call_us": round(t_arr * 1e6, 3)}))
'''


def run(cache_dir: str) -> dict:
    """Run the spike in a fresh interpreter (numba's cache needs a real source file)."""
    script = os.path.join(cache_dir, "numba_spike.py")
    with open(script, "w") as f:
        f.write(CHILD)
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(cache_dir, "cache"))
    out = subprocess.run([sys.executable, script], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(out.stderr)
    return json.loads(out.stdout)


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        cold = run(d)
        warm = run(d)
    print(json.dumps({"bench": "numba_option", "cold_cache": cold, "warm_cache": warm}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
