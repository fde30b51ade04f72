# Envelopes that tighten without a cliff: the main job's whole flight
# (missions/scenarios/fleet_flight.yaml: 4 vehicles take off, fly the paper's 30 s helix, land; gusts
# 0.4 m/s; on the state feed with the flight noise), the paper's envelope scaled about the
# reference (0.5x to 1.0x its margins) x mean wind along x (0, 1.5, 3 m/s) x 10 seeds, relative trigger, the flight
# preset (no step-1 adaptation, bounded barrier gain: docs/envelope_mechanism.md).
#   .venv/bin/hexa-fleet sweep missions/sweeps/tight_envelopes.yaml --out runs/tight-envelopes
# The same points with the paper's position laws: tight_envelopes_before.yaml.
name: tight-envelopes
scenario: ../scenarios/fleet_flight.yaml
set:                             # flown on the state feed with the flight noise (missions/scenarios/flight_helix.yaml's)
  sensors: {feed: state}
  noise: {position_std_m: 0.002, velocity_std_mps: 0.02, angle_std_rad: 0.001, rate_std_rps: 0.003}
axes:
  envelope_scale: [0.5, 0.6, 0.75, 0.9, 1.0]
  wind.mean_w_mps: [[0, 0, 0], [1.5, 0, 0], [3, 0, 0]]
  seed: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  strategy: [relative]
