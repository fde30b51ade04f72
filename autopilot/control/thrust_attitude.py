"""Position-channel forces -> collective thrust and attitude reference (docs/controller.md §9, eq. 25).

Frame: world W, z up (docs/controller.md §1.1). Inputs are the position-channel forces of eq. (24)

    u1 = (cψ sθ cφ + sψ sφ) U1,   u2 = (sψ sθ cφ − cψ sφ) U1,   u3 = (cθ cφ) U1 − m g     [N]

and eq. (25) inverts them for (U1, φ_d, θ_d) given ψ_d:

    U1  = sqrt(u1² + u2² + (u3 + m g)²)
    φ_d = arcsin((u1 sinψ_d − u2 cosψ_d) / U1)
    θ_d = arctan((u1 cosψ_d + u2 sinψ_d) / (u3 + m g))

Limits (all off by default, which reproduces the paper literally, including its arctan
flip when u3 + m g < 0, docs/controller.md §9, §15 item 9):

* vertical floor ``floor_frac`` = ε > 0: u3 + m g ≥ ε·m g (keeps the thrust pointing up).
* tilt limit ``tilt_max_rad`` > 0, mode ``"box"`` or ``"cone"``:
    - ``"cone"``: the angle between the thrust vector and +z is ≤ the limit. The vertical
      component is kept and the horizontal force (u1, u2) is scaled down (direction kept);
    - ``"box"``: |φ_d| ≤ limit and |θ_d| ≤ limit separately (clip each angle); U1 is then
      recomputed as (u3 + m g)/(cos φ_d cos θ_d) so that the vertical force is kept.
  With a tilt limit the vertical component is floored at 0: a downward demand (u3 + m g < 0)
  cannot be met by a tilt-limited thrust, so it becomes zero thrust, not an inverted attitude.
* thrust limits ``thrust_min_n`` / ``thrust_max_n`` > 0: clip U1 last (direction kept).

Never NaN for finite inputs: the arcsin argument is clipped to [−1, 1] and a zero vertical
force gives θ_d = ±π/2 (the limit of arctan), zero total thrust gives level angles.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

HALF_PI = 0.5 * math.pi


@dataclass(frozen=True, slots=True)
class ThrustAttitudeLimits:
    """Limits applied in eq. (25); a value of 0 switches that limit off.

    floor_frac:   ε, floor of the vertical force u3 + m g ≥ ε m g [-], 0 = off
    tilt_max_rad: maximum tilt [rad], 0 = off; must be < π/2
    tilt_mode:    "box" (|φ_d|, |θ_d| ≤ limit each) or "cone" (thrust-vector tilt ≤ limit)
    thrust_min_n: minimum collective thrust [N], 0 = off
    thrust_max_n: maximum collective thrust [N], 0 = off
    """

    floor_frac: float = 0.0
    tilt_max_rad: float = 0.0
    tilt_mode: str = "cone"
    thrust_min_n: float = 0.0
    thrust_max_n: float = 0.0


PAPER_LIMITS = ThrustAttitudeLimits()


class ThrustAttitude(NamedTuple):
    """Output of eq. (25): thrust [N], roll and pitch references [rad], any limit active."""

    thrust_n: float
    roll_d_rad: float
    pitch_d_rad: float
    limited: bool


def _arctan_ratio(num: float, den: float) -> float:
    """arctan(num/den) as printed in eq. (25) (not atan2); ±π/2 at den = 0, 0 for 0/0."""
    if den != 0.0:
        return math.atan(num / den)
    if num == 0.0:
        return 0.0
    return math.copysign(HALF_PI, num)


def thrust_attitude(u1_n: float, u2_n: float, u3_n: float, yaw_d_rad: float, mass_kg: float,
                    g_mps2: float, limits: ThrustAttitudeLimits = PAPER_LIMITS) -> ThrustAttitude:
    """Eq. (25) with optional limits.

    u1_n, u2_n, u3_n: position-channel forces of eq. (24) in W [N] (u3 excludes gravity)
    yaw_d_rad:        yaw reference ψ_d [rad]
    mass_kg, g_mps2:  nominal mass [kg] and gravity [m/s²]
    returns ThrustAttitude(U1 [N], φ_d [rad], θ_d [rad], limited)
    """
    limited = False
    mg = mass_kg * g_mps2
    fz = u3_n + mg
    if limits.floor_frac > 0.0 and fz < limits.floor_frac * mg:
        fz = limits.floor_frac * mg
        limited = True
    tilt = limits.tilt_max_rad
    if tilt > 0.0 and fz < 0.0:
        fz = 0.0
        limited = True
    if tilt > 0.0 and limits.tilt_mode == "cone":
        h = math.hypot(u1_n, u2_n)
        h_max = fz * math.tan(tilt)
        if h > h_max:
            k = h_max / h
            u1_n *= k
            u2_n *= k
            limited = True
    s_psi = math.sin(yaw_d_rad)
    c_psi = math.cos(yaw_d_rad)
    fwd = u1_n * c_psi + u2_n * s_psi  # = U1 sθ cφ
    side = u1_n * s_psi - u2_n * c_psi  # = U1 sφ
    thrust = math.sqrt(u1_n * u1_n + u2_n * u2_n + fz * fz)
    if thrust > 0.0:
        r = side / thrust
        roll = math.asin(1.0 if r > 1.0 else (-1.0 if r < -1.0 else r))
    else:
        roll = 0.0
    pitch = _arctan_ratio(fwd, fz)
    if tilt > 0.0 and limits.tilt_mode == "box" and (abs(roll) > tilt or abs(pitch) > tilt):
        roll = max(-tilt, min(tilt, roll))
        pitch = max(-tilt, min(tilt, pitch))
        thrust = fz / (math.cos(roll) * math.cos(pitch))
        limited = True
    if limits.thrust_max_n > 0.0 and thrust > limits.thrust_max_n:
        thrust = limits.thrust_max_n
        limited = True
    if limits.thrust_min_n > 0.0 and thrust < limits.thrust_min_n:
        thrust = limits.thrust_min_n
        limited = True
    return tuple.__new__(ThrustAttitude, (thrust, roll, pitch, limited))  # = ThrustAttitude(...), per-tick speed
