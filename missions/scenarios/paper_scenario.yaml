# The paper's simulation (Cao et al. 2021, Section 4; docs/controller.md §14.1, §11):
# 4 followers on the decoupled channel plant, 30 s of helix at 1 ms.
name: paper-decoupled
mission: ../plans/paper_helix.yaml
mode: decoupled
duration_s: 30.0
dt_s: 0.001
seed: 1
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
