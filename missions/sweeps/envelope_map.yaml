# The envelope map of the flying fleet: how tight an envelope the cascade holds
# against how much wind. The paper's envelope scaled about the reference (0.5x to 1.5x its
# margins) x mean wind along x (0 to 6 m/s, the scenario's 0.4 m/s gusts on top) x 10 seeds,
# relative trigger, 30 s of the helix each (missions/scenarios/flight_helix.yaml: 4 vehicles, sensor noise).
#   .venv/bin/hexa-fleet sweep missions/sweeps/envelope_map.yaml --out runs/envelope-map
name: envelope-map
scenario: ../scenarios/flight_helix.yaml
duration_s: 30
axes:
  envelope_scale: [0.5, 0.75, 1.0, 1.25, 1.5]
  wind.mean_w_mps: [[0, 0, 0], [2, 0, 0], [4, 0, 0], [6, 0, 0]]
  seed: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  strategy: [relative]
