# hexafleet controller parameters: the one table, each entry with its metadata. Loaded and validated by
# autopilot/params/vehicle_params.py; the same table feeds the MAVLink parameter protocol (names are
# MAVLink param_ids, <= 16 chars, sent as REAL32) and the docs.
# Fields: group, type (float | int: integer-valued; enums list their values), default, min,
# max (inclusive), unit, description. Defaults are the paper's values (docs/controller.md §13.3)
# and the choices where the paper is silent (§13.2); per-vehicle defaults are UAV1's. Presets in presets/.
# A limit or switch at 0 is off (the paper has none).

# --- attitude ---
ATT_C1_R: {group: attitude, type: float, default: 2.0, min: 0.001, max: 1000.0, unit: 1/s, description: 'c_{i,11}: step-1 gain of the roll channel, eq. (10); per vehicle'}
ATT_C2_R: {group: attitude, type: float, default: 2.0, min: 0.0, max: 1000.0, unit: 1/s, description: 'c_{i,12}: step-2 gain of the roll channel, eq. (19); per vehicle'}
ATT_R1_R: {group: attitude, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{i,11}: rate of the Theta1 law, eq. (11), roll'}
ATT_S1_R: {group: attitude, type: float, default: 100.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{i,11}: leakage of the Theta1 law, eq. (11), roll'}
ATT_R2_R: {group: attitude, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{i,12}: rate of the Theta2 law, eq. (19), roll'}
ATT_S2_R: {group: attitude, type: float, default: 80.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{i,12}: leakage of the Theta2 law, eq. (19), roll'}
ATT_RB_R: {group: attitude, type: float, default: 0.01, min: 0.0, max: 1000.0, unit: '-', description: 'rbar_{i,1}: rate of the d-hat law, eq. (19), roll'}
ATT_SB_R: {group: attitude, type: float, default: 20.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigmabar_{i,1}: leakage of the d-hat law, eq. (19), roll'}
ATT_W1_R: {group: attitude, type: float, default: 0.1, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{i,11}: tanh width in alpha1, eq. (10), roll (docs/controller.md §13.2 choice 0.1)'}
ATT_W2_R: {group: attitude, type: float, default: 0.1, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{i,12}: tanh width in alpha2 and omega, eqs. (15), (19), roll (docs/controller.md §13.2 choice 0.1)'}
ATT_E0_R: {group: attitude, type: float, default: 0.2, min: 0.0, max: 1000.0, unit: rad^0.5/s, description: 'epsilon_{i,120}: SMD gain on alpha1, eq. (12), roll'}
ATT_E1_R: {group: attitude, type: float, default: 0.2, min: 0.0, max: 10000.0, unit: rad/s^3, description: 'epsilon_{i,121}: SMD slope limit on alpha1, eq. (12), roll'}
ATT_UN_R: {group: attitude, type: float, default: 40.0, min: 0.001, max: 10000.0, unit: rad/s^2, description: 'u_{i,1N}: channel-input saturation level, eq. (6), roll'}
ATT_C1_P: {group: attitude, type: float, default: 3.0, min: 0.001, max: 1000.0, unit: 1/s, description: 'c_{i,21}: step-1 gain of the pitch channel, eq. (10); per vehicle'}
ATT_C2_P: {group: attitude, type: float, default: 2.5, min: 0.0, max: 1000.0, unit: 1/s, description: 'c_{i,22}: step-2 gain of the pitch channel, eq. (19); per vehicle'}
ATT_R1_P: {group: attitude, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{i,21}: rate of the Theta1 law, eq. (11), pitch'}
ATT_S1_P: {group: attitude, type: float, default: 80.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{i,21}: leakage of the Theta1 law, eq. (11), pitch'}
ATT_R2_P: {group: attitude, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{i,22}: rate of the Theta2 law, eq. (19), pitch'}
ATT_S2_P: {group: attitude, type: float, default: 80.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{i,22}: leakage of the Theta2 law, eq. (19), pitch'}
ATT_RB_P: {group: attitude, type: float, default: 0.01, min: 0.0, max: 1000.0, unit: '-', description: 'rbar_{i,2}: rate of the d-hat law, eq. (19), pitch'}
ATT_SB_P: {group: attitude, type: float, default: 20.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigmabar_{i,2}: leakage of the d-hat law, eq. (19), pitch'}
ATT_W1_P: {group: attitude, type: float, default: 0.1, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{i,21}: tanh width in alpha1, eq. (10), pitch (docs/controller.md §13.2 choice 0.1)'}
ATT_W2_P: {group: attitude, type: float, default: 0.1, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{i,22}: tanh width in alpha2 and omega, eqs. (15), (19), pitch (docs/controller.md §13.2 choice 0.1)'}
ATT_E0_P: {group: attitude, type: float, default: 0.2, min: 0.0, max: 1000.0, unit: rad^0.5/s, description: 'epsilon_{i,220}: SMD gain on alpha1, eq. (12), pitch'}
ATT_E1_P: {group: attitude, type: float, default: 0.2, min: 0.0, max: 10000.0, unit: rad/s^3, description: 'epsilon_{i,221}: SMD slope limit on alpha1, eq. (12), pitch'}
ATT_UN_P: {group: attitude, type: float, default: 40.0, min: 0.001, max: 10000.0, unit: rad/s^2, description: 'u_{i,2N}: channel-input saturation level, eq. (6), pitch'}
ATT_C1_Y: {group: attitude, type: float, default: 6.0, min: 0.001, max: 1000.0, unit: 1/s, description: 'c_{i,31}: step-1 gain of the yaw channel, eq. (10); per vehicle'}
ATT_C2_Y: {group: attitude, type: float, default: 2.5, min: 0.0, max: 1000.0, unit: 1/s, description: 'c_{i,32}: step-2 gain of the yaw channel, eq. (19); per vehicle'}
ATT_R1_Y: {group: attitude, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{i,31}: rate of the Theta1 law, eq. (11), yaw'}
ATT_S1_Y: {group: attitude, type: float, default: 80.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{i,31}: leakage of the Theta1 law, eq. (11), yaw'}
ATT_R2_Y: {group: attitude, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{i,32}: rate of the Theta2 law, eq. (19), yaw'}
ATT_S2_Y: {group: attitude, type: float, default: 80.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{i,32}: leakage of the Theta2 law, eq. (19), yaw'}
ATT_RB_Y: {group: attitude, type: float, default: 0.01, min: 0.0, max: 1000.0, unit: '-', description: 'rbar_{i,3}: rate of the d-hat law, eq. (19), yaw'}
ATT_SB_Y: {group: attitude, type: float, default: 20.0, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigmabar_{i,3}: leakage of the d-hat law, eq. (19), yaw'}
ATT_W1_Y: {group: attitude, type: float, default: 0.1, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{i,31}: tanh width in alpha1, eq. (10), yaw (docs/controller.md §13.2 choice 0.1)'}
ATT_W2_Y: {group: attitude, type: float, default: 0.1, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{i,32}: tanh width in alpha2 and omega, eqs. (15), (19), yaw (docs/controller.md §13.2 choice 0.1)'}
ATT_E0_Y: {group: attitude, type: float, default: 0.2, min: 0.0, max: 1000.0, unit: rad^0.5/s, description: 'epsilon_{i,320}: SMD gain on alpha1, eq. (12), yaw'}
ATT_E1_Y: {group: attitude, type: float, default: 0.2, min: 0.0, max: 10000.0, unit: rad/s^3, description: 'epsilon_{i,321}: SMD slope limit on alpha1, eq. (12), yaw'}
ATT_UN_Y: {group: attitude, type: float, default: 40.0, min: 0.001, max: 10000.0, unit: rad/s^2, description: 'u_{i,3N}: channel-input saturation level, eq. (6), yaw'}
ATT_FF_EN:
  group: attitude
  type: int
  default: 0
  min: 0
  max: 1
  unit: '-'
  values: {0: 'off', 1: 'on'}
  description: feed forward the own reference rate into alpha1 (docs/controller.md §5.6); 0 = paper
ATT_FF_E0: {group: attitude, type: float, default: 3.0, min: 0.0, max: 1000.0, unit: rad^0.5/s, description: SMD gain epsilon0 on the own attitude reference (feed-forward only; not in the paper)}
ATT_FF_E1: {group: attitude, type: float, default: 4.0, min: 0.0, max: 10000.0, unit: rad/s^2, description: SMD slope limit epsilon1 on the own attitude reference (feed-forward only; not in the paper)}
# --- trigger ---
TRIG_STRATEGY:
  group: trigger
  type: int
  default: 2
  min: 0
  max: 2
  unit: '-'
  values: {0: fixed, 1: switching, 2: relative}
  description: event-trigger rule on the actuator link (docs/controller.md §6.1)
TRIG_LAMBDA: {group: trigger, type: float, default: 0.8, min: 0.001, max: 0.999, unit: '-', description: 'lambda_i: relative threshold gain, eqs. (13), (15); per vehicle'}
TRIG_MU: {group: trigger, type: float, default: 0.05, min: 1.0e-06, max: 100.0, unit: rad/s^2, description: 'mu_i: absolute threshold floor, eq. (13); per vehicle'}
TRIG_LAMBDA_Y: {group: trigger, type: float, default: 0.0, min: 0.0, max: 0.999, unit: '-', description: 'lambda of the yaw channel alone (0 = TRIG_LAMBDA): yaw has a fraction of roll/pitch authority'}
TRIG_MU_Y: {group: trigger, type: float, default: 0.0, min: 0.0, max: 100.0, unit: rad/s^2, description: 'mu of the yaw channel alone (0 = TRIG_MU)'}
TRIG_MUBAR_K: {group: trigger, type: float, default: 1.2, min: 1.0001, max: 100.0, unit: '-', description: mubar_i = K mu_i/(1 - lambda_i) in eq. (15); must exceed 1 (docs/controller.md §5.4 choice 1.2)}
TRIG_MFIX_K: {group: trigger, type: float, default: 1.0, min: 0.001, max: 1000.0, unit: '-', description: 'fixed rule: m_fix = K mu_i (docs/controller.md §6.2 default K = 1)'}
TRIG_D: {group: trigger, type: float, default: 1.0, min: 1.0e-06, max: 10000.0, unit: rad/s^2, description: 'switching rule: level D of |vartheta| where the rule switches (docs/controller.md §6.2)'}
TRIG_MSW_K: {group: trigger, type: float, default: 1.0, min: 0.001, max: 1000.0, unit: '-', description: 'switching rule: m_sw = K (lambda_i D + mu_i) (docs/controller.md §6.2 default K = 1)'}
# --- position ---
POS_C1_X: {group: position, type: float, default: 10.0, min: 0.001, max: 1000.0, unit: 1/s, description: 'c_{1,1}: step-1 gain of the x axis, eq. (30)'}
POS_C2_X: {group: position, type: float, default: 10.0, min: 0.0, max: 1000.0, unit: 1/s, description: 'c_{1,2}: step-2 gain of the x axis, eq. (35)'}
POS_R1_X: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{1,1}: rate of the Theta1 law, eq. (32), x'}
POS_S1_X: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{1,1}: leakage of the Theta1 law, eq. (32), x'}
POS_R2_X: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{1,2}: rate of the Theta2 law, eq. (36), x'}
POS_S2_X: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{1,2}: leakage of the Theta2 law, eq. (36), x'}
POS_RB_X: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'rbar_1: rate of the d-hat law, eq. (36), x'}
POS_SB_X: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigmabar_1: leakage of the d-hat law, eq. (36), x'}
POS_W1_X: {group: position, type: float, default: 0.02, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{1,1}: tanh width in a1, eq. (30), x (docs/controller.md §13.2 choice 0.02)'}
POS_W2_X: {group: position, type: float, default: 0.02, min: 1.0e-06, max: 100.0, unit: m/s, description: 'varpi_{1,2}: tanh width in u, eq. (35), x (docs/controller.md §13.2 choice 0.02)'}
POS_E0_X: {group: position, type: float, default: 0.2, min: 0.0, max: 1000.0, unit: (m/s)^0.5/s, description: 'epsilon_{1,20}: SMD gain on a1, eq. (34), x'}
POS_E1_X: {group: position, type: float, default: 0.2, min: 0.0, max: 10000.0, unit: m/s^3, description: 'epsilon_{1,21}: SMD slope limit on a1, eq. (34), x'}
POS_C1_Y: {group: position, type: float, default: 18.0, min: 0.001, max: 1000.0, unit: 1/s, description: 'c_{2,1}: step-1 gain of the y axis, eq. (30)'}
POS_C2_Y: {group: position, type: float, default: 40.0, min: 0.0, max: 1000.0, unit: 1/s, description: 'c_{2,2}: step-2 gain of the y axis, eq. (35)'}
POS_R1_Y: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{2,1}: rate of the Theta1 law, eq. (32), y'}
POS_S1_Y: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{2,1}: leakage of the Theta1 law, eq. (32), y'}
POS_R2_Y: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{2,2}: rate of the Theta2 law, eq. (36), y'}
POS_S2_Y: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{2,2}: leakage of the Theta2 law, eq. (36), y'}
POS_RB_Y: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'rbar_2: rate of the d-hat law, eq. (36), y'}
POS_SB_Y: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigmabar_2: leakage of the d-hat law, eq. (36), y'}
POS_W1_Y: {group: position, type: float, default: 0.02, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{2,1}: tanh width in a1, eq. (30), y (docs/controller.md §13.2 choice 0.02)'}
POS_W2_Y: {group: position, type: float, default: 0.02, min: 1.0e-06, max: 100.0, unit: m/s, description: 'varpi_{2,2}: tanh width in u, eq. (35), y (docs/controller.md §13.2 choice 0.02)'}
POS_E0_Y: {group: position, type: float, default: 0.2, min: 0.0, max: 1000.0, unit: (m/s)^0.5/s, description: 'epsilon_{2,20}: SMD gain on a1, eq. (34), y'}
POS_E1_Y: {group: position, type: float, default: 0.2, min: 0.0, max: 10000.0, unit: m/s^3, description: 'epsilon_{2,21}: SMD slope limit on a1, eq. (34), y'}
POS_C1_Z: {group: position, type: float, default: 10.0, min: 0.001, max: 1000.0, unit: 1/s, description: 'c_{3,1}: step-1 gain of the z axis, eq. (30)'}
POS_C2_Z: {group: position, type: float, default: 40.0, min: 0.0, max: 1000.0, unit: 1/s, description: 'c_{3,2}: step-2 gain of the z axis, eq. (35)'}
POS_R1_Z: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{3,1}: rate of the Theta1 law, eq. (32), z'}
POS_S1_Z: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{3,1}: leakage of the Theta1 law, eq. (32), z'}
POS_R2_Z: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'r_{3,2}: rate of the Theta2 law, eq. (36), z'}
POS_S2_Z: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigma_{3,2}: leakage of the Theta2 law, eq. (36), z'}
POS_RB_Z: {group: position, type: float, default: 0.1, min: 0.0, max: 1000.0, unit: '-', description: 'rbar_3: rate of the d-hat law, eq. (36), z'}
POS_SB_Z: {group: position, type: float, default: 1.5, min: 0.0, max: 10000.0, unit: 1/s, description: 'sigmabar_3: leakage of the d-hat law, eq. (36), z'}
POS_W1_Z: {group: position, type: float, default: 0.02, min: 1.0e-06, max: 100.0, unit: '-', description: 'varpi_{3,1}: tanh width in a1, eq. (30), z (docs/controller.md §13.2 choice 0.02)'}
POS_W2_Z: {group: position, type: float, default: 0.02, min: 1.0e-06, max: 100.0, unit: m/s, description: 'varpi_{3,2}: tanh width in u, eq. (35), z (docs/controller.md §13.2 choice 0.02)'}
POS_E0_Z: {group: position, type: float, default: 0.2, min: 0.0, max: 1000.0, unit: (m/s)^0.5/s, description: 'epsilon_{3,20}: SMD gain on a1, eq. (34), z'}
POS_E1_Z: {group: position, type: float, default: 0.2, min: 0.0, max: 10000.0, unit: m/s^3, description: 'epsilon_{3,21}: SMD slope limit on a1, eq. (34), z'}
POS_PHI: {group: position, type: float, default: 0.1, min: 1.0e-09, max: 1000.0, unit: 1/s^2, description: 'Phi > 0 inside the square root of cbar, eq. (31)'}
POS_DIFF:
  group: position
  type: int
  default: 0
  min: 0
  max: 1
  unit: '-'
  values: {0: smd, 1: dsc}
  description: 'derivative estimate of a1: 0 = SMD (eq. 34), 1 = DSC filter (docs/controller.md §3.2)'
POS_DSC_TAU: {group: position, type: float, default: 0.05, min: 0.0001, max: 10.0, unit: s, description: DSC filter time constant tau (docs/controller.md §13.2 choice 0.05 s)}
POS_DSC_S2:
  group: position
  type: int
  default: 0
  min: 0
  max: 1
  unit: '-'
  values: {0: a1, 1: filtered}
  description: 'DSC only: 0 = s2 = eta2 - a1 (docs/controller.md §8.5), 1 = classic s2 = eta2 - a_f'
POS_FF_EN:
  group: position
  type: int
  default: 0
  min: 0
  max: 1
  unit: '-'
  values: {0: 'off', 1: 'on'}
  description: feed the reference acceleration forward and differentiate a1 - yd_dot only (docs/controller.md §8.5); 0 = paper
POS_XI_BOUND:
  group: position
  type: int
  default: 0
  min: 0
  max: 1
  unit: '-'
  values: {0: off, 1: derived}
  description: 'bounded barrier gain: 0 = the paper; 1 = xi <= K_crit - (c2+1/2)(c1+cbar), K_crit of the sampled cascade model (outer_loop_stability.py)'
POS_DIST_ACC: {group: position, type: float, default: 1.0, min: 0.0, max: 100.0, unit: m/s^2, description: 'equivalent disturbance an envelope must absorb: with POS_XI_BOUND 1 a margin <= POS_DIST_ACC/K_crit is refused at upload/arming (1.0: the flight scenarios to 3 m/s of wind, docs/envelope_mechanism.md; 0 = no floor)'}
POS_DEN_MIN: {group: position, type: float, default: 1.0e-06, min: 1.0e-12, max: 0.01, unit: m^2, description: 'floor of the denominator of xi at/after the barrier, eq. (29) guard (docs/controller.md §8.4)'}
# --- rbf ---
RBF_NODES: {group: rbf, type: int, default: 7, min: 1, max: 101, unit: '-', description: number of Gaussian nodes (odd) of every Psi (docs/controller.md §2)}
RBF_CMAX: {group: rbf, type: float, default: 2.0, min: 0.0, max: 1000.0, unit: '-', description: 'centres span [-CMAX, CMAX] on the diagonal (docs/controller.md §2)'}
RBF_WIDTH: {group: rbf, type: float, default: 2.0, min: 1.0e-06, max: 1000.0, unit: '-', description: Gaussian width w (docs/controller.md §2)}
RBF_DIV: {group: rbf, type: float, default: 1.0, min: 0.01, max: 100.0, unit: '-', description: 'kappa in the exponent divisor kappa w^2: 1 = /w^2 (docs/controller.md §2 choice), 2 = /(2w^2)'}
# --- limits ---
LIM_VFLOOR: {group: limits, type: float, default: 0.0, min: 0.0, max: 0.99, unit: '-', description: floor u3 + m g >= eps m g in eq. (25); 0 = off (paper)}
LIM_TILT_RAD: {group: limits, type: float, default: 0.0, min: 0.0, max: 1.5, unit: rad, description: maximum tilt of the attitude reference in eq. (25); 0 = off (paper)}
LIM_TILT_MODE:
  group: limits
  type: int
  default: 1
  min: 0
  max: 1
  unit: '-'
  values: {0: box, 1: cone}
  description: 'tilt limit shape: 0 = box (|roll_d|, |pitch_d| each), 1 = cone (thrust-vector tilt)'
LIM_THR_MIN_N: {group: limits, type: float, default: 0.0, min: 0.0, max: 10000.0, unit: N, description: minimum collective thrust U1; 0 = off (paper)}
LIM_THR_MAX_N: {group: limits, type: float, default: 0.0, min: 0.0, max: 10000.0, unit: N, description: maximum collective thrust U1; 0 = off (paper)}
# --- rates ---
RATE_INNER_DIV: {group: rates, type: int, default: 1, min: 1, max: 1000, unit: '-', description: 'attitude loop runs every N physics ticks (1 = every tick, 1 kHz at dt 1 ms)'}
RATE_OUTER_DIV: {group: rates, type: int, default: 1, min: 1, max: 1000, unit: '-', description: position loop runs every N physics ticks; must be a multiple of RATE_INNER_DIV}
# --- vehicle ---
VEH_MASS_KG: {group: vehicle, type: float, default: 2.0, min: 0.01, max: 1000.0, unit: kg, description: 'nominal mass m used by eqs. (25), (35)'}
VEH_JX: {group: vehicle, type: float, default: 1.2416, min: 1.0e-06, max: 1000.0, unit: kg m^2, description: 'nominal inertia Jx (torque U2 = Jx u_roll, eq. 6)'}
VEH_JY: {group: vehicle, type: float, default: 1.2416, min: 1.0e-06, max: 1000.0, unit: kg m^2, description: 'nominal inertia Jy (torque U3 = Jy u_pitch, eq. 6)'}
VEH_JZ: {group: vehicle, type: float, default: 2.4832, min: 1.0e-06, max: 1000.0, unit: kg m^2, description: 'nominal inertia Jz (torque U4 = Jz u_yaw, eq. 6)'}
VEH_GRAV: {group: vehicle, type: float, default: 9.81, min: 0.1, max: 100.0, unit: m/s^2, description: gravity g used by eq. (25) (docs/controller.md §13.2 choice 9.81)}
# --- failsafe (autopilot/mission/failsafe.py; PX4's names and values where PX4 has them) ---
COM_DL_LOSS_T: {group: failsafe, type: float, default: 10.0, min: 1.0, max: 300.0, unit: s, description: 'ground-station link lost after this long without a GCS heartbeat (ground link wall clock, PX4 COM_DL_LOSS_T)'}
NAV_DLL_ACT:
  group: failsafe
  type: int
  default: 0
  min: 0
  max: 3
  unit: '-'
  values: {0: 'disabled', 1: 'hold', 2: 'return', 3: 'land'}
  description: action on ground-station link loss (PX4 NAV_DLL_ACT; terminate/lockdown not offered)
GF_ACTION:
  group: failsafe
  type: int
  default: 2
  min: 0
  max: 5
  unit: '-'
  values: {0: 'none', 1: 'warning', 2: 'hold', 3: 'return', 5: 'land'}
  description: action on a geofence breach (PX4 GF_ACTION; 4 terminate not offered)
GF_MAX_HOR_DIST: {group: failsafe, type: float, default: 0.0, min: 0.0, max: 10000.0, unit: m, description: 'geofence: maximum horizontal distance from home, 0 = off (PX4 GF_MAX_HOR_DIST)'}
GF_MAX_VER_DIST: {group: failsafe, type: float, default: 0.0, min: 0.0, max: 10000.0, unit: m, description: 'geofence: maximum height above home, 0 = off (PX4 GF_MAX_VER_DIST)'}
ENV_BREACH_ACT:
  group: failsafe
  type: int
  default: 0
  min: 0
  max: 2
  unit: '-'
  values: {0: 'warning', 1: 'hold', 2: 'land'}
  description: action on the first sample outside the constraint envelope in an episode (hexafleet)
EKF2_NOAID_TOUT: {group: failsafe, type: float, default: 5.0, min: 0.5, max: 60.0, unit: s, description: 'raw feed: the position estimate is invalid after this long without a fused GPS position (PX4 EKF2_NOAID_TOUT); flying a plan the vehicle lands'}
COM_POS_FS_EPH: {group: failsafe, type: float, default: 5.0, min: 0.05, max: 100.0, unit: m, description: 'raw feed: the position estimate is invalid above this 1-sigma horizontal accuracy (PX4 COM_POS_FS_EPH); flying a plan the vehicle lands'}
# --- navigation ---
NAV_ACC_RAD: {group: navigation, type: float, default: 2.0, min: 0.05, max: 200.0, unit: m, description: 'waypoint acceptance radius when the item gives none (PX4 NAV_ACC_RAD); MISSION_ITEM_REACHED waits for it'}
# --- battery failsafe (PX4's names and meanings; the simulator's BATTERY_STATUS remaining %) ---
BAT_LOW_THR: {group: failsafe, type: float, default: 0.15, min: 0.12, max: 0.5, unit: '-', description: 'low battery: a warning at this remaining fraction (PX4 BAT_LOW_THR)'}
BAT_CRIT_THR: {group: failsafe, type: float, default: 0.07, min: 0.05, max: 0.45, unit: '-', description: 'critical battery: COM_LOW_BAT_ACT at this remaining fraction (PX4 BAT_CRIT_THR)'}
BAT_EMERGEN_THR: {group: failsafe, type: float, default: 0.05, min: 0.03, max: 0.4, unit: '-', description: 'emergency battery: land at this remaining fraction unless COM_LOW_BAT_ACT is 0 (PX4 BAT_EMERGEN_THR)'}
COM_LOW_BAT_ACT:
  group: failsafe
  type: int
  default: 0
  min: 0
  max: 3
  unit: '-'
  values: {0: 'warning', 1: 'return', 2: 'land', 3: 'return at critical, land at emergency'}
  description: action at the critical battery level (PX4 COM_LOW_BAT_ACT; 1 is PX4's earlier return mode)
