"""The envelope scaled about the reference: each margin k -> s k, per axis and side (studies of
how tight an envelope the cascade holds; ``hexa-fleet sweep``'s ``envelope_scale`` axis)."""
from __future__ import annotations

import dataclasses
import math

from contracts.mission import AxisEnvelope, Bound, Mission, SineTerm


def _reference_bound(mission: Mission, axis: int) -> Bound:
    """The helix coordinate on ``axis`` written as a Bound (x, y: sines; z: a ramp)."""
    h = mission.helix
    if axis == 2:
        return Bound(h.centre_m[2], h.climb_rate_mps, ())
    phase = h.phase_rad + (0.5 * math.pi if axis == 1 else 0.0)  # y_d = r cos(.) = r sin(. + pi/2)
    return Bound(h.centre_m[axis], 0.0, (SineTerm(h.radius_m, h.angular_rate_rps, phase),))


def _blend(a: Bound, b: Bound, wa: float, wb: float) -> Bound:
    """wa·a + wb·b as one Bound (sums of terms)."""
    return Bound(wa * a.constant_m + wb * b.constant_m, wa * a.rate_mps + wb * b.rate_mps,
                 tuple(SineTerm(wa * s.amplitude_m, s.angular_rate_rps, s.phase_rad) for s in a.sines)
                 + tuple(SineTerm(wb * s.amplitude_m, s.angular_rate_rps, s.phase_rad) for s in b.sines))


def scale_envelope(mission: Mission, scale: float) -> Mission:
    """Margins scaled about the reference: bound' = y_d + s (bound − y_d), per axis and side."""
    env = []
    for n in range(3):
        ref = _reference_bound(mission, n)
        e = mission.envelope[n]
        env.append(AxisEnvelope(_blend(e.lower, ref, scale, 1.0 - scale), _blend(e.upper, ref, scale, 1.0 - scale)))
    return dataclasses.replace(mission, envelope=(env[0], env[1], env[2]))
