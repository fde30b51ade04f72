# Flight mode: the cascade on the rigid six-rotor with the realistic 2 kg hexarotor.
# Per vehicle: BLF position loop -> eq. (25) with tilt/thrust limits -> own attitude reference ->
# generalised consensus attitude loop (docs/controller.md §12) -> event trigger -> mixer -> rotor commands.
# Physical disturbances only (drag, seeded wind and gusts, seeded measurement noise); no g, f.
# Gains: the `flight` preset (docs/flight_tuning.md). Vehicles spawn at rest, level, at their
# helix start y_d(0) + offset = (0, 0.5, 0) + offset.
name: flight-helix
mission: ../plans/flight_helix_mission.yaml
mode: cascade
duration_s: 30.0
dt_s: 0.001
exchange_dt_s: 0.002           # lockstep exchange = the flight preset's attitude loop (RATE_INNER_DIV 2)
seed: 1
plant:
  kind: rigid
  airframe: hexa_2kg
wind:                          # light breeze (Beaufort 1-2) with turbulence
  mean_w_mps: [1.5, 0.5, 0.0]  # ~1.6 m/s mean
  gust_std_mps: 0.4            # Gauss-Markov gusts per axis, std 0.4 m/s
  gust_time_constant_s: 2.0
noise:                         # white, per 1 ms sample, on the state sent to the controllers
  position_std_m: 0.002        # mm: RTK-GNSS / motion-capture-aided EKF (raw RTK ~1 cm, mocap < 1 mm)
  velocity_std_mps: 0.02       # cm/s: EKF velocity with RTK / optical flow (PX4 EKF2 ~0.02-0.05)
  angle_std_rad: 0.001         # mrad: roll/pitch of a tactical-grade AHRS / EKF (~0.05 deg)
  rate_std_rps: 0.003          # ~0.17 deg/s: MEMS gyro (BMI088 0.014 deg/s/rtHz) after the 80 Hz LPF
graph:                         # docs/controller.md §11 spanning tree, weights 0.05 (docs/flight_tuning.md "Consensus weights")
  leader_gains: [1, 1, 1, 1]   # b_i > 0 for all (docs/controller.md §11): anchors each vehicle to its own reference
  adjacency:                   # a_im = 0.05 (2 ms exchange; 0.1 at 1 ms); with 1 (and b 1/3/3/3) followers diverge on 6 of 10 seeds
    - [0.0, 0.0, 0.0, 0.0]
    - [0.05, 0.0, 0.0, 0.0]
    - [0.0, 0.05, 0.0, 0.0]
    - [0.05, 0.0, 0.05, 0.0]
controller:
  preset: flight
  strategy: relative
vehicles:
  - {position_m: [0.0, 0.5, 2.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [2.5, 0.5, 2.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 3.0, 2.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [2.5, 3.0, 2.0], euler_rad: [0.0, 0.0, 0.0]}
