# Below what the upload check accepts: tight_envelopes.yaml's flight at 0.1x-0.3x
# the paper's margins (x/y 9-27 mm at the tightest instants). The in-process runner flies an
# envelope as given; a SITL vehicle refuses 0.1x-0.2x at upload (9-18 mm, below the 20 mm it
# holds against POS_DIST_ACC 1.0 m/s^2; autopilot/control/envelope_feasibility.py) and accepts 0.3x.
#   .venv/bin/hexa-fleet sweep missions/sweeps/tight_envelopes_below.yaml --out runs/tight-envelopes-below
name: tight-envelopes-below
scenario: ../scenarios/fleet_flight.yaml
set:                             # flown on the state feed with the flight noise (missions/scenarios/flight_helix.yaml's)
  sensors: {feed: state}
  noise: {position_std_m: 0.002, velocity_std_mps: 0.02, angle_std_rad: 0.001, rate_std_rps: 0.003}
axes:
  envelope_scale: [0.1, 0.15, 0.2, 0.3]
  wind.mean_w_mps: [[0, 0, 0], [1.5, 0, 0], [3, 0, 0]]
  seed: [1, 2, 3, 4, 5]
  strategy: [relative]
