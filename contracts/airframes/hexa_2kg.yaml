# A realistic 2 kg, ~550 mm hexarotor (F550 / DJI-class frame) for the rigid plant.
# Same rotor numbering and spin pattern as the paper (controller-spec §1.5).
#
# Sources and scaling:
#  * Inertia: PX4's Gazebo "x500_base" model (PX4-gazebo-models, models/x500_base/model.sdf):
#    mass 2.0 kg, Ixx = Iyy = 0.02167, Izz = 0.0400 kg·m², rotors at (±0.174, ±0.174) m,
#    i.e. arm 0.246 m. Scaled to our 0.275 m arm at the same mass: the arm/motor mass sits
#    at the arm tips, so J ∝ L²: factor (0.275/0.246)² = 1.25 -> 0.0271, 0.0271, 0.0500.
#    (The Typhoon H480 hexa of PX4 SITL, 2.02 kg, has 0.011/0.015/0.021 — a more compact
#    frame; our values are in the 0.02–0.03 / 0.04–0.05 range of 550 mm hexas.)
#  * Rotor speed: x500 maxRotVelocity = 1000 rad/s (10" props, 4S). Lift constant chosen for a
#    thrust-to-weight ratio of 2 (hover at half of max thrust): 6 b Ω_max² = 2 m g
#    -> b = 2·2·9.81 / (6·1000²) = 6.54e-6 N/(rad/s)² (x500: 8.55e-6 on 4 rotors).
#  * Yaw torque constant: x500 momentConstant 0.016 m (torque/thrust) -> υ = 0.016 b = 1.05e-7.
#  * Motor time constant: x500 timeConstantUp/Down 0.0125/0.025 s; measured 10" prop
#    propulsion units are 0.02–0.05 s. We take 0.03 s.
#  * Rotor inertia: 10" prop (~12 g, slender rod m l²/12 ≈ 6.5e-5) plus motor bell ≈ 1e-5.
#  * Drag K: 0.2 N·s/m horizontal, 0.25 vertical (range 0.1–0.3 of identified
#    multirotor linear drag; order of magnitude, not an identification of this frame).
#  * Damping torque d: NEGATIVE, i.e. real aerodynamic damping opposing rotation
#    (D = diag(d)·Θ̇, eq. 1), unlike the paper's +0.1. Order-of-magnitude estimate, not identified.
# Authority at hover (all rotors at Ω_h = 707 rad/s, ±Δw = 5e5): roll torque ≈ 3.6 N·m (≈ 130
# rad/s², pitch ≈ 115) so u_N = 40 rad/s² is reachable; yaw torque is only ≈ ±0.31 N·m (≈ 6 rad/s²):
# on a real hexa the rotor limits bind on yaw long before u_N (spec §1.6).
name: hexa_2kg
mass_kg: 2.0
inertia_kgm2: [0.0271, 0.0271, 0.0500]
rotors:
  - {azimuth_deg: 30.0, arm_m: 0.275, spin: 1}
  - {azimuth_deg: -30.0, arm_m: 0.275, spin: -1}
  - {azimuth_deg: -90.0, arm_m: 0.275, spin: 1}
  - {azimuth_deg: -150.0, arm_m: 0.275, spin: -1}
  - {azimuth_deg: 150.0, arm_m: 0.275, spin: 1}
  - {azimuth_deg: 90.0, arm_m: 0.275, spin: -1}
lift_constant_n_per_radps2: 6.54e-6
drag_torque_constant_nm_per_radps2: 1.05e-7
rotor_inertia_kgm2: 7.5e-5
rotor_speed_min_radps: 100.0     # idle speed of an armed ESC (~10 % of max)
rotor_speed_max_radps: 1000.0
motor_time_constant_s: 0.03
drag_coeff_nspm: [0.2, 0.2, 0.25]
damping_torque_coeff_nmsprad: [-0.02, -0.02, -0.005]
channel_input_limit_radps2: 40.0
gravity_mps2: 9.81
