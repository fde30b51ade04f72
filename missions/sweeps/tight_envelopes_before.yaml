# tight_envelopes.yaml with the paper's position laws: step-1 adaptation at the paper's rate
# (POS_R1 0.1), the paper's unbounded barrier gain (POS_XI_BOUND 0), one trigger threshold for
# every channel (lambda 0.5, mu 1) and the own-reference-rate feed-forward on (ATT_FF_EN 1).
# Same points; the left half of docs/envelope_mechanism.md's held map.
#   .venv/bin/hexa-fleet sweep missions/sweeps/tight_envelopes_before.yaml --out runs/tight-envelopes-before
name: tight-envelopes-before
scenario: ../scenarios/fleet_flight.yaml
set:                             # flown on the state feed with the flight noise (missions/scenarios/flight_helix.yaml's)
  sensors: {feed: state}
  noise: {position_std_m: 0.002, velocity_std_mps: 0.02, angle_std_rad: 0.001, rate_std_rps: 0.003}
axes:
  envelope_scale: [0.5, 0.6, 0.75, 0.9, 1.0]
  wind.mean_w_mps: [[0, 0, 0], [1.5, 0, 0], [3, 0, 0]]
  seed: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  strategy: [relative]
  params.POS_R1_X: [0.1]
  params.POS_R1_Y: [0.1]
  params.POS_R1_Z: [0.1]
  params.POS_XI_BOUND: [0]
  params.TRIG_LAMBDA: [0.5]
  params.TRIG_MU: [1.0]
  params.TRIG_LAMBDA_Y: [0]
  params.TRIG_MU_Y: [0]
  params.ATT_FF_EN: [1]
