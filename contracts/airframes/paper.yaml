# The airframe of Cao et al. 2021, Section 4 (docs/controller.md §13.3, §13.2, §10.1).
# Given in the paper: m, J, u_N. Not given (docs/controller.md §13.2 choices): K, d, J_r, b, L, υ, g.
# The paper's inertia (J ≈ 1.24 kg·m²) and u_N = 40 rad/s² do not match a real 2 kg
# hexarotor (docs/controller.md §10.3): this table reproduces the paper, not a vehicle.
# No battery: the paper plant takes channel forces (eqs. 6, 24), not rotor speeds, so there is no
# rotor power to draw; its vehicles report "no battery" (contracts/LOCKSTEP.md, BAT_PER_US 0).
name: paper
mass_kg: 2.0
inertia_kgm2: [1.2416, 1.2416, 2.4832]
# Paper geometry (docs/controller.md §10.1): rotor r at azimuth 30° − 60°(r−1), numbered clockwise seen
# from above; odd rotors spin clockwise (+1, +yaw reaction torque), even counter-clockwise.
rotors:
  - {azimuth_deg: 30.0, arm_m: 0.3, spin: 1}
  - {azimuth_deg: -30.0, arm_m: 0.3, spin: -1}
  - {azimuth_deg: -90.0, arm_m: 0.3, spin: 1}
  - {azimuth_deg: -150.0, arm_m: 0.3, spin: -1}
  - {azimuth_deg: 150.0, arm_m: 0.3, spin: 1}
  - {azimuth_deg: 90.0, arm_m: 0.3, spin: -1}
lift_constant_n_per_radps2: 3.0e-5          # b (docs/controller.md §13.2)
drag_torque_constant_nm_per_radps2: 7.5e-7  # υ (docs/controller.md §13.2)
rotor_inertia_kgm2: 6.0e-5                  # J_r (docs/controller.md §13.2)
# Not in the paper. Hover needs Ω = sqrt(m g / (6 b)) ≈ 330.2 rad/s; Ω_max = 600 rad/s gives
# max thrust 64.8 N ≈ 3.3 m g, so hover is feasible with room to manoeuvre. Motors can stop.
rotor_speed_min_radps: 0.0
rotor_speed_max_radps: 600.0
motor_time_constant_s: 0.0                  # the paper has no motor lag
drag_coeff_nspm: [0.01, 0.01, 0.01]         # K = 0.01·I (docs/controller.md §13.2)
# D = diag(d)·Θ̇ (eq. 1) with the +0.1 chosen for it (docs/controller.md §13.2): note the sign
# ADDS energy (anti-damping); it is the paper's unknown disturbance, kept literally.
damping_torque_coeff_nmsprad: [0.1, 0.1, 0.1]
channel_input_limit_radps2: 40.0            # u_N (docs/controller.md §13.3), eq. (6) saturation
gravity_mps2: 9.81
