# Flight preset: the paper's controller structure (BLF, SMD, adaptive laws, event
# triggering, auxiliary system) retuned to fly in cascade on the rigid 2 kg hexarotor
# (contracts/airframes/hexa_2kg.yaml). Every change from presets/paper.yaml and the measurement
# that justified it: docs/flight_tuning.md. Parameters not listed take ../params.yaml defaults.
description: flight on hexa_2kg in cascade (any fleet size, 1 ms physics, 2 ms exchange); docs/flight_tuning.md
common:
  # vehicle model = the airframe (hexa_2kg.yaml): m, J
  VEH_MASS_KG: 2.0
  VEH_JX: 0.0271
  VEH_JY: 0.0271
  VEH_JZ: 0.0500
  VEH_GRAV: 9.81
  # attitude: time-scale separation (docs/controller.md §8.6), roll/pitch fast, yaw slow
  ATT_C1_R: 15.0
  ATT_C1_P: 15.0
  ATT_C1_Y: 4.0
  ATT_C2_R: 30.0
  ATT_C2_P: 30.0
  ATT_C2_Y: 6.0
  ATT_R1_R: 0.1
  ATT_R1_P: 0.1
  ATT_R1_Y: 0.1
  ATT_S1_R: 100.0
  ATT_S1_P: 80.0
  ATT_S1_Y: 80.0
  ATT_R2_R: 0.1
  ATT_R2_P: 0.1
  ATT_R2_Y: 0.1
  ATT_S2_R: 80.0
  ATT_S2_P: 80.0
  ATT_S2_Y: 80.0
  ATT_RB_R: 0.01
  ATT_RB_P: 0.01
  ATT_RB_Y: 0.01
  ATT_SB_R: 20.0
  ATT_SB_P: 20.0
  ATT_SB_Y: 20.0
  ATT_W1_R: 0.1
  ATT_W1_P: 0.1
  ATT_W1_Y: 0.1
  ATT_W2_R: 0.1
  ATT_W2_P: 0.1
  # yaw: varpi_2 0.3 (eq. 15): with 0.1 the mu-bar relay's linear zone |z2| < varpi_2/mubar = 0.04 rad/s
  # flips +-(1+lambda)mubar = 3.6 rad/s^2 (60 % of u_N) -> yaw events 12-13 % of ticks; 0.3: 6.2-6.6 %
  # (docs/flight_tuning.md "Yaw's linear band")
  ATT_W2_Y: 0.3
  ATT_E0_R: 0.2
  ATT_E0_P: 0.2
  ATT_E0_Y: 0.2
  ATT_E1_R: 0.2
  ATT_E1_P: 0.2
  ATT_E1_Y: 0.2
  # u_N per channel <= max torque / J at hover (docs/controller.md §10.3): roll 3.6 N m / 0.0271 = 133,
  # pitch 3.1 / 0.0271 = 115, yaw 0.31 / 0.05 = 6.2 rad/s^2
  ATT_UN_R: 100.0
  ATT_UN_P: 100.0
  ATT_UN_Y: 6.0
  # own-reference-rate feed-forward off: with the bounded barrier it buys no
  # margin (15 s of flight_helix: 0.837 with, 0.838 without), and its differentiator on the 50 Hz
  # reference staircase made most yaw events (955 -> 170; docs/envelope_mechanism.md)
  ATT_FF_EN: 0
  ATT_FF_E0: 0.5
  ATT_FF_E1: 0.5
  # trigger (relative threshold, eq. 13)
  TRIG_STRATEGY: 2
  TRIG_MUBAR_K: 1.2
  TRIG_MFIX_K: 1.0
  TRIG_D: 1.0
  TRIG_MSW_K: 1.0
  # position axes x, y, z
  POS_C1_X: 1.0
  POS_C1_Y: 1.0
  POS_C1_Z: 1.0
  POS_C2_X: 5.0
  POS_C2_Y: 5.0
  POS_C2_Z: 5.0
  # no step-1 adaptation: on a rigid body step 1 is exact kinematics (eta1' = eta2),
  # there is no g_{n,1} for Theta1 to learn, and its tanh(xi s1 Psi1/varpi1) is a relay whose
  # amplitude grows with xi: at 0.75x the paper's margins it steps the velocity reference by
  # 0.87 m/s per sign change of s1 and throws the cascade out (docs/envelope_mechanism.md)
  POS_R1_X: 0.0
  POS_R1_Y: 0.0
  POS_R1_Z: 0.0
  POS_S1_X: 1.5
  POS_S1_Y: 1.5
  POS_S1_Z: 1.5
  POS_R2_X: 0.1
  POS_R2_Y: 0.1
  POS_R2_Z: 0.1
  POS_S2_X: 1.5
  POS_S2_Y: 1.5
  POS_S2_Z: 1.5
  POS_RB_X: 0.1
  POS_RB_Y: 0.1
  POS_RB_Z: 0.1
  POS_SB_X: 1.5
  POS_SB_Y: 1.5
  POS_SB_Z: 1.5
  POS_W1_X: 0.02
  POS_W1_Y: 0.02
  POS_W1_Z: 0.02
  POS_W2_X: 0.02
  POS_W2_Y: 0.02
  POS_W2_Z: 0.02
  POS_E0_X: 0.2
  POS_E0_Y: 0.2
  POS_E0_Z: 0.2
  POS_E1_X: 0.2
  POS_E1_Y: 0.2
  POS_E1_Z: 0.2
  POS_PHI: 0.1
  # bounded barrier gain: xi <= K_crit - (c2+1/2)(c1+cbar), K_crit of the sampled
  # cascade model (autopilot/control/outer_loop_stability.py; ~50 1/s^2 here, the simulation's
  # 52-58): the barrier's stiffness never outruns the attitude loop (docs/envelope_mechanism.md)
  POS_XI_BOUND: 1
  POS_DIFF: 0
  POS_DSC_TAU: 0.05
  POS_DSC_S2: 0
  POS_FF_EN: 1
  RBF_NODES: 7
  RBF_CMAX: 2.0
  RBF_WIDTH: 2.0
  RBF_DIV: 1.0
  # limits in eq. (25)
  LIM_VFLOOR: 0.2
  LIM_TILT_RAD: 0.6
  LIM_TILT_MODE: 1
  LIM_THR_MIN_N: 3.9
  LIM_THR_MAX_N: 35.0
  RATE_INNER_DIV: 2
  RATE_OUTER_DIV: 20
  # relative trigger (docs/flight_tuning.md "The event trigger"), the same for every vehicle: no instances list, so the
  # preset serves a fleet of any size (missions/scenarios/fleet16_flight.yaml)
  # roll/pitch lambda 0.7, mu 3 rad/s^2 (of u_N 100): the position loop's velocity noise in the
  # attitude reference does not fire every outer sample (events 9 % of the attitude-loop
  # samples, 17 % with lambda 0.5, mu 1); yaw keeps lambda 0.5, mu 1 (u_N 6: a wider threshold drives its
  # mubar relay, 1.2 mu/(1 - lambda)); docs/envelope_mechanism.md
  TRIG_LAMBDA: 0.7
  TRIG_MU: 3.0
  TRIG_LAMBDA_Y: 0.5
  TRIG_MU_Y: 1.0
