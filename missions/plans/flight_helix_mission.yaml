# The paper's helix and envelope (Cao et al. 2021, Section 4; docs/controller.md §14.1), flown by
# four vehicles of a real fleet, each about its own offset (docs/controller.md §12.1):
#   x_d = 0.5 sin t, y_d = 0.5 cos t, z_d = 0.5 t, psi_d = sin(0.5 t)  (+ offset)
#   x in (0.4 sin t - 0.5, 0.6 + 0.1 cos t), y in (0.4 cos t - 0.5, 0.6 + 0.1 sin t),
#   z in (0.5 t - 0.8, 0.5 t + 0.8)   (all + offset; x/y margins down to 0.09 m)
# Offsets: a 2.5 m square at 2 m height. Each envelope is 1.0-1.6 m wide per axis, so two
# vehicles inside their own envelopes are always >= 2.5 - 1.6 = 0.9 m apart on x or y (the BLF
# does not prevent collisions, docs/controller.md §12); flying the same helix in step they stay ~2.5 m apart.
# The 2 m height puts the helix start in the air (z = 0 is the ground of the rigid plant).
helix:
  centre_m: [0.0, 0.0, 0.0]
  radius_m: 0.5
  angular_rate_rps: 1.0
  phase_rad: 0.0
  climb_rate_mps: 0.5
  yaw_amplitude_rad: 1.0
  yaw_angular_rate_rps: 0.5
  duration_s: 120.0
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
  - [0.0, 0.0, 2.0]
  - [2.5, 0.0, 2.0]
  - [0.0, 2.5, 2.0]
  - [2.5, 2.5, 2.0]
