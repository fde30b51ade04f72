# One revolution of the paper's helix (Cao et al. 2021, Section 4; docs/controller.md §14.1),
# flown as part of a whole flight (missions/scenarios/flight_full.yaml): take-off -> helix -> landing.
#   x_d = 0.5 sin t, y_d = 0.5 cos t, z_d = 0.5 t, psi_d = sin(0.5 t)      (+ offset)
# Envelope: the paper's, about each vehicle's offset (x/y margins down to 0.09 m).
# Offsets: a 2.5 m square at 1.5 m height, so the helix starts 1.5 m above each launch pad
# (the vehicles spawn on the ground at (0, 0.5, 0) + offset, under their helix start).
helix:
  centre_m: [0.0, 0.0, 0.0]
  radius_m: 0.5
  angular_rate_rps: 1.0
  phase_rad: 0.0
  climb_rate_mps: 0.5
  yaw_amplitude_rad: 1.0
  yaw_angular_rate_rps: 0.5
  duration_s: 6.5
envelope:
  x:
    lower: {constant_m: -0.5, sines: [{amplitude_m: 0.4, angular_rate_rps: 1.0, phase_rad: 0.0}]}
    upper: {constant_m: 0.6, sines: [{amplitude_m: 0.1, angular_rate_rps: 1.0, phase_rad: 1.5707963267948966}]}
  y:
    lower: {constant_m: -0.5, sines: [{amplitude_m: 0.4, angular_rate_rps: 1.0, phase_rad: 1.5707963267948966}]}
    upper: {constant_m: 0.6, sines: [{amplitude_m: 0.1, angular_rate_rps: 1.0, phase_rad: 0.0}]}
  z:
    lower: {constant_m: -0.8, rate_mps: 0.5}
    upper: {constant_m: 0.8, rate_mps: 0.5}
offsets_m:
  - [0.0, 0.0, 1.5]
  - [2.5, 0.0, 1.5]
  - [0.0, 2.5, 1.5]
  - [2.5, 2.5, 1.5]
