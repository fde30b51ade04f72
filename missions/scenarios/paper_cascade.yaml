# The paper's controller and gains flown in cascade on the rigid six-rotor with the paper's airframe:
# each position loop flies through its own real attitude (docs/controller.md §12). Expected to diverge.
name: paper-cascade
mission: ../plans/paper_helix.yaml
mode: cascade
duration_s: 30.0
dt_s: 0.001
seed: 1
plant:
  kind: rigid
  airframe: paper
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
vehicles:                      # spawned in the air at the helix start, level (docs/controller.md §12.2)
  - {position_m: [0.0, 0.5, 0.0001], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 0.5, 0.0001], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 0.5, 0.0001], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 0.5, 0.0001], euler_rad: [0.0, 0.0, 0.0]}
