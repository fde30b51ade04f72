# The main job's fleet: four rigid hexa_2kg vehicles resting on the ground under
# their helix starts take off, enter the paper's helix C2, fly its 30 s, leave it C2, descend,
# touch down at 0.2 m/s and disarm, each on its own estimate: the simulator sends each autopilot its
# IMU, magnetometer, barometer and GPS (contracts/sensor_models.py), not its state, and a vehicle
# aligns at the first GPS fix. Mission time t = 0 is the helix start. Flown by
# missions/fly_paper_mission.sh through hexa-fleet up and hexa-gcs (mission uploaded from
# missions/plans/paper_helix_fleet.yaml; the file named below is used by --in-process runs).
# Segments and envelopes: autopilot/mission/flight_plan.py, flight_plan_build.py; in-process rules
# and report: fleet/in_process_flight.py. Gains: the `flight` preset (cascade).
name: fleet-flight
mission: ../plans/paper_helix_fleet.yaml
mode: cascade
dt_s: 0.001
exchange_dt_s: 0.002           # lockstep exchange = the flight preset's attitude loop (RATE_INNER_DIV 2)
seed: 1
plant:
  kind: rigid
  airframe: hexa_2kg
wind:                          # light breeze with turbulence (as missions/scenarios/flight_helix.yaml)
  mean_w_mps: [1.5, 0.5, 0.0]
  gust_std_mps: 0.4
  gust_time_constant_s: 2.0
sensors:                       # the raw feed: HIL_SENSOR every exchange, HIL_GPS at 5 Hz 120 ms late
  feed: raw                    # (contracts/LOCKSTEP.md); each vehicle flies on its own estimator (docs/estimator.md)
graph:                         # docs/controller.md §11 spanning tree, weights 0.1, b_i = 1 (docs/flight_tuning.md "Consensus weights": ground starts)
  leader_gains: [1, 1, 1, 1]   # with b 1/3/3/3, a 1: seeds 1, 2 have UAV4 diverge in the helix (state feed)
  adjacency:
    - [0.0, 0.0, 0.0, 0.0]
    - [0.1, 0.0, 0.0, 0.0]
    - [0.0, 0.1, 0.0, 0.0]
    - [0.1, 0.0, 0.1, 0.0]
broadcast:                     # neighbour-broadcast trigger: publish e_i when it moved by
  mode: relative               # 0.1 |e_sent| + 0.01 rad; ~93 % fewer messages than one per tick,
  lam: 0.1                     # envelopes held on seeds 1-3 in process on the state feed (0 violations, same margins)
  mu: 0.01
controller:
  preset: flight
  strategy: relative
flight:
  takeoff: true
  land: true
  transit_margin_m: 0.5        # transit envelope about the reference outside the helix
  cruise_mps: 1.0
  climb_mps: 1.0
  descent_mps: 1.0
  touchdown_mps: 0.2
  accel_mps2: 0.5
  entry_s: 3.0                 # helix entry/exit quintics and their margin blends
  spinup_s: 1.0
  settle_s: 5.0
vehicles:                      # resting on the ground (z = 0) under each helix start (0, 0.5) + offset
  - {position_m: [0.0, 0.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [2.5, 0.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 3.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [2.5, 3.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
