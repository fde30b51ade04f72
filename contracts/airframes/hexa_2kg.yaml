# A realistic 2 kg, ~550 mm hexarotor (F550 / DJI-class frame) for the rigid plant.
# Same rotor numbering and spin pattern as the paper (docs/controller.md §10.1).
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
# on a real hexa the rotor limits bind on yaw long before u_N (docs/controller.md §10.3).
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
# Battery (contracts/battery_pack.py; model: simulator/battery.py):
#  * 4S 5000 mAh LiPo: the pack class F550-size hexas fly (3S-4S, 4000-6000 mAh; a 4S 5000 mAh
#    pack weighs ~0.55 kg, inside the 2.0 kg above); x500's 10" props are sized for 4S.
#  * Pack resistance 0.03 ohm: chargers measure 3-6 mOhm per cell on new 5000 mAh 30-50C packs
#    (12-24 mOhm for 4S) plus ~5 mOhm of leads, XT60 and power module; 0.03 is a used pack.
#  * OCV per cell: the widely published resting-voltage chart of LiPo cells (4.20 V full,
#    3.85 V at half charge, 3.27 V empty, the knee below 10 %), the chart LiPo chargers and
#    hobby battery checkers use; PX4's BAT_V_CHARGED 4.05 / BAT_V_EMPTY 3.5-3.6 V are the same
#    cells under load.
#  * Drive efficiency 0.75: ESC ~0.95 x outrunner motor ~0.8 at part load (motor data sheets put
#    400-900 KV outrunners at 75-85 % near hover), i.e. rotor shaft power υ Ω³ per rotor / 0.75.
#  * Avionics 0.3 A at the pack: flight controller, GNSS, telemetry radio and receiver draw
#    ~3.5-4.5 W through the 5 V BEC (no companion computer).
# Hover (Ω_h = 707 rad/s): shaft power 6 υ Ω_h³ = 223 W (37 W per rotor; the ideal induced power
# of a 10" rotor at 3.3 N is 17 W, i.e. figure of merit ~0.45), 297 W electrical: 18.6 A at full
# charge, 21.8 A at 5 %, ~14.8 min from full to empty in hover (10-15 min is what such hexas fly).
# Full throttle (all rotors at Ω_max): 630 W shaft, 840 W electrical, ~60 A at 14 V (12C).
battery:
  cells: 4
  capacity_mah: 5000
  internal_resistance_ohm: 0.03
  ocv_per_cell_v:
    - [0.00, 3.27]
    - [0.05, 3.61]
    - [0.10, 3.69]
    - [0.15, 3.71]
    - [0.20, 3.73]
    - [0.25, 3.75]
    - [0.30, 3.77]
    - [0.35, 3.79]
    - [0.40, 3.80]
    - [0.45, 3.82]
    - [0.50, 3.84]
    - [0.55, 3.85]
    - [0.60, 3.87]
    - [0.65, 3.91]
    - [0.70, 3.95]
    - [0.75, 3.98]
    - [0.80, 4.02]
    - [0.85, 4.08]
    - [0.90, 4.11]
    - [0.95, 4.15]
    - [1.00, 4.20]
  drive_efficiency: 0.75
  avionics_current_a: 0.3
