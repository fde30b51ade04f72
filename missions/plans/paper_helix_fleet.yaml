# The paper's mission flown by a real fleet (Cao et al. 2021, Section 4; docs/controller.md §14.1,
# §12.1): the paper's helix and time-varying envelope, about each vehicle's own offset
# (a 2.5 m square, 1.5 m up, so the four rigid six-rotors never share airspace). The paper's
# own single-reference run is missions/plans/paper_helix.yaml (all offsets zero).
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
offsets_m:           # one per vehicle: the helix and its envelope move with the offset
  - [0.0, 0.0, 1.5]
  - [2.5, 0.0, 1.5]
  - [0.0, 2.5, 1.5]
  - [2.5, 2.5, 1.5]
