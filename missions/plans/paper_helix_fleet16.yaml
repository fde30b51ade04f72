# The paper's mission flown by a fleet of 16: the paper's helix and time-varying
# envelope (as missions/plans/paper_helix_fleet.yaml), about each vehicle's own offset on a 4 x 4 grid
# 2.5 m apart, 1.5 m up, so no two rigid six-rotors share airspace (each helix and its envelope
# stay within 0.6 m of its offset horizontally).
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
offsets_m:           # one per vehicle, row by row: sysid 4r + c + 1 at (2.5 c, 2.5 r)
  - [0.0, 0.0, 1.5]
  - [2.5, 0.0, 1.5]
  - [5.0, 0.0, 1.5]
  - [7.5, 0.0, 1.5]
  - [0.0, 2.5, 1.5]
  - [2.5, 2.5, 1.5]
  - [5.0, 2.5, 1.5]
  - [7.5, 2.5, 1.5]
  - [0.0, 5.0, 1.5]
  - [2.5, 5.0, 1.5]
  - [5.0, 5.0, 1.5]
  - [7.5, 5.0, 1.5]
  - [0.0, 7.5, 1.5]
  - [2.5, 7.5, 1.5]
  - [5.0, 7.5, 1.5]
  - [7.5, 7.5, 1.5]
