# A fleet of 16: sixteen rigid hexa_2kg vehicles on a 4 x 4 grid 2.5 m apart, resting
# on the ground under their helix starts, take off, fly the paper's helix and envelope about
# their own offsets (missions/plans/paper_helix_fleet16.yaml), land and disarm; the main job's wind,
# raw sensors, preset, exchange period and neighbour-broadcast trigger (missions/scenarios/fleet_flight.yaml).
#   .venv/bin/hexa-fleet run missions/scenarios/fleet16_flight.yaml --in-process
#   PATH="$PWD/.venv/bin:$PATH" bash missions/fly_paper_mission.sh missions/scenarios/fleet16_flight.yaml missions/plans/paper_helix_fleet16.yaml
name: fleet16-flight
mission: ../plans/paper_helix_fleet16.yaml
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
graph:                         # spanning tree from UAV1 over the 4 x 4 grid (docs/controller.md §11): each vehicle hears its
  leader_gains: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]   # left neighbour, the first of a row the first of the row above;
  adjacency:                   # weights 0.1 and b_i = 1 as the 4-vehicle fleet (docs/flight_tuning.md)
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0]
    - [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0]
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
  - {position_m: [5.0, 0.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [7.5, 0.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 3.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [2.5, 3.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [5.0, 3.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [7.5, 3.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 5.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [2.5, 5.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [5.0, 5.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [7.5, 5.5, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [0.0, 8.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [2.5, 8.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [5.0, 8.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
  - {position_m: [7.5, 8.0, 0.0], euler_rad: [0.0, 0.0, 0.0]}
