"""``LandDetector``: ground contact from the vehicle's own estimate (pure), in place of the
simulator's truth on the raw feed.

A reduced form of PX4's multicopter land detector (``vehicle_land_detected``): "ground contact"
there needs a vertical speed under LNDMC_Z_VEL_MAX (0.25 m/s) and a low thrust setpoint, "landed"
the contact held for a trigger time. Here the ground is flat at the height where the navigator
aligned (the vehicle rests on it then), and

  * contact:  height above that ground < ``max_height_m`` (0.15 m: three times the estimate's
              RMS height error on the raw feed), |vertical speed| < ``max_vz_mps`` (0.1 m/s: half
              the flight plans' touchdown speed, so a vehicle still sinking onto the ground is
              not at rest; PX4's LNDMC_Z_VEL_MAX is 0.25 m/s beside its thrust test) and
              horizontal speed < ``max_vxy_mps`` (0.5 m/s);
  * landed:   contact held for ``trigger_s`` (0.3 s); the flight manager adds its own touchdown
              confirmation (autopilot/mission/flight_manager.py TOUCHDOWN_CONFIRM_S) before it
              disarms;
  * in air:   at once when contact is lost (a climb above the ground band, or speed); a landed
              vehicle keeps its contact up to ``landed_max_vz_mps`` (0.25 m/s, PX4's
              LNDMC_Z_VEL_MAX) of vertical speed, so the resting estimate's vertical-speed noise
              does not lift it off while the climb above the band does;
  * disarmed: landed, whatever the estimate does (as PX4's land detector: a vehicle with its
              rotors stopped rests; at rest the estimate's vertical speed can pass 0.1 m/s while
              the filter converges), the contact counted as held.

There is no thrust test: the controllers' collective commands differ by mode, and the height band
already separates a hover from a rest. The detector starts landed (a vehicle aligns at rest).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class LandDetector:
    max_height_m: float = 0.15
    max_vz_mps: float = 0.1
    landed_max_vz_mps: float = 0.25
    max_vxy_mps: float = 0.5
    trigger_s: float = 0.3
    dt_s: float = 0.002
    ground_up_m: float = 0.0     # the ground's height in W (z up) [m]
    landed: bool = True
    _contact_s: float = 0.0

    def reset(self, ground_up_m: float) -> None:
        """Landed on the ground at ``ground_up_m`` (the alignment height)."""
        self.ground_up_m = ground_up_m
        self.landed = True
        self._contact_s = self.trigger_s

    def update(self, z_up_m: float, vel_w_mps, armed: bool = True) -> bool:
        """One exchange's estimate (W height, W velocity) and whether the vehicle is armed; returns ``landed``."""
        if not armed:
            self.landed = True
            self._contact_s = self.trigger_s
            return True
        vx, vy, vz = vel_w_mps
        vz_max = self.landed_max_vz_mps if self.landed else self.max_vz_mps
        contact = (z_up_m - self.ground_up_m < self.max_height_m and abs(vz) < vz_max
                   and vx * vx + vy * vy < self.max_vxy_mps * self.max_vxy_mps)
        if not contact:
            self._contact_s = 0.0
            self.landed = False
        else:
            self._contact_s += self.dt_s
            if self._contact_s >= self.trigger_s - 1e-9:
                self.landed = True
        return self.landed
