# The paper's simulation (docs/controller.md §14.1) with a documented, seeded measurement-noise model:
# sensor noise is what brings event counts to Table-1 scale (docs/controller.md §14.3).
name: paper-decoupled-noise
mission: ../plans/paper_helix.yaml
mode: decoupled
duration_s: 30.0
dt_s: 0.001
seed: 1
noise:                         # seeded white measurement noise on the state sent to the controllers
  position_std_m: 0.0
  velocity_std_mps: 0.0
  angle_std_rad: 0.001         # 1 mrad: a good AHRS
  rate_std_rps: 0.01           # 1 crad/s: a filtered MEMS gyro
plant:
  kind: paper
  airframe: paper
  paper_disturbances: true
  z_disturbance_scale: 0.1     # docs/controller.md §15 item 9: the literal g_32 makes u3 + mg < 0
graph:                         # docs/controller.md §11: leader -> 1, 1 -> 2, 2 -> 3, 1 -> 4, 3 -> 4
  leader_gains: [1, 0, 0, 0]
  adjacency:
    - [0, 0, 0, 0]
    - [1, 0, 0, 0]
    - [0, 1, 0, 0]
    - [1, 0, 1, 0]
controller:
  preset: paper
  strategy: relative
vehicles:                      # P(0) = (0.1, 0.4, 0) (§13.2 choice); attitudes of §14.1
  - {position_m: [0.1, 0.4, 0.0], euler_rad: [0.1, 0.2, 0.2]}
  - {position_m: [0.1, 0.4, 0.0], euler_rad: [0.2, 0.1, 0.2]}
  - {position_m: [0.1, 0.4, 0.0], euler_rad: [0.3, 0.4, 0.1]}
  - {position_m: [0.1, 0.4, 0.0], euler_rad: [0.5, 0.1, 0.5]}
