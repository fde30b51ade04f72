# The rest of the flight acceptance study as a sweep (docs/flight_tuning.md): 120 s of the helix, level spawns and the paper's initial attitude errors
# (docs/controller.md §14.1, UAV1..4), seed 1, relative trigger.
#   .venv/bin/hexa-fleet sweep missions/sweeps/flight_long_and_tilted.yaml --out runs/flight-long
name: flight-long-and-tilted
scenario: ../scenarios/flight_helix.yaml
duration_s: 120
axes:
  vehicles:
    - - {position_m: [0.0, 0.5, 2.0], euler_rad: [0.0, 0.0, 0.0]}
      - {position_m: [2.5, 0.5, 2.0], euler_rad: [0.0, 0.0, 0.0]}
      - {position_m: [0.0, 3.0, 2.0], euler_rad: [0.0, 0.0, 0.0]}
      - {position_m: [2.5, 3.0, 2.0], euler_rad: [0.0, 0.0, 0.0]}
    - - {position_m: [0.0, 0.5, 2.0], euler_rad: [0.1, 0.2, 0.2]}
      - {position_m: [2.5, 0.5, 2.0], euler_rad: [0.2, 0.1, 0.2]}
      - {position_m: [0.0, 3.0, 2.0], euler_rad: [0.3, 0.4, 0.1]}
      - {position_m: [2.5, 3.0, 2.0], euler_rad: [0.5, 0.1, 0.5]}
  seed: [1]
