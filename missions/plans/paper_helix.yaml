# The paper's mission (Cao et al. 2021, Section 4; docs/controller.md §14.1).
# Reference: x_d = 0.5 sin t, y_d = 0.5 cos t, z_d = 0.5 t, psi_d = sin(0.5 t).
# Envelope (absolute bounds about each vehicle's offset, as functions of mission time t):
#   x in (0.4 sin t - 0.5, 0.6 + 0.1 cos t),  y in (0.4 cos t - 0.5, 0.6 + 0.1 sin t),
#   z in (0.5 t - 0.8, 0.5 t + 0.8).  A bound is c0 + rate*t + sum amp*sin(w t + phase).
helix:
  centre_m: [0.0, 0.0, 0.0]
  radius_m: 0.5
  angular_rate_rps: 1.0
  phase_rad: 0.0
  climb_rate_mps: 0.5
  yaw_amplitude_rad: 1.0
  yaw_angular_rate_rps: 0.5
  duration_s: 30.0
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
offsets_m:           # one per vehicle; the paper flies all four on the same reference
  - [0.0, 0.0, 0.0]
  - [0.0, 0.0, 0.0]
  - [0.0, 0.0, 0.0]
  - [0.0, 0.0, 0.0]
