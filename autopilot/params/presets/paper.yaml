# The paper's complete controller set (Cao et al. 2021, Section 4; docs/controller.md §13.3),
# with the choices of §13.2 where the text is garbled or silent.
# `common` applies to every vehicle; `instances[i]` to vehicle instance i (MAVLink sysid i+1)
# and overrides `common`. A vehicle whose instance has no entry is refused: the paper flies
# exactly 4 followers, and inventing gains for a fifth would be a silent guess. Any parameter
# not listed takes the default of ../params.yaml.
description: Cao et al. 2021, Section 4 (4 followers, decoupled channels, 1 kHz)
common:
  # attitude, all channels q = roll (R), pitch (P), yaw (Y)
  ATT_R1_R: 0.1
  ATT_R1_P: 0.1
  ATT_R1_Y: 0.1
  ATT_S1_R: 100.0      # sigma_{i,q1} = (100, 80, 80): vector read as per channel q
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
  ATT_W1_R: 0.1        # docs/controller.md §13.2: varpi rendered as omega in the text
  ATT_W1_P: 0.1
  ATT_W1_Y: 0.1
  ATT_W2_R: 0.1
  ATT_W2_P: 0.1
  ATT_W2_Y: 0.1
  ATT_E0_R: 0.2
  ATT_E0_P: 0.2
  ATT_E0_Y: 0.2
  ATT_E1_R: 0.2
  ATT_E1_P: 0.2
  ATT_E1_Y: 0.2
  ATT_UN_R: 40.0
  ATT_UN_P: 40.0
  ATT_UN_Y: 40.0
  ATT_FF_EN: 0
  # trigger (relative threshold, eq. 13); mubar = 1.2 mu/(1 - lambda) (docs/controller.md §5.4 choice)
  TRIG_STRATEGY: 2
  TRIG_MUBAR_K: 1.2
  TRIG_MFIX_K: 1.0
  TRIG_D: 1.0
  TRIG_MSW_K: 1.0
  # position axes x, y, z
  POS_C1_X: 10.0
  POS_C1_Y: 18.0
  POS_C1_Z: 10.0
  POS_C2_X: 10.0
  POS_C2_Y: 40.0
  POS_C2_Z: 40.0
  POS_R1_X: 0.1
  POS_R1_Y: 0.1
  POS_R1_Z: 0.1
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
  POS_DIFF: 0          # SMD
  POS_DSC_TAU: 0.05
  POS_DSC_S2: 0
  POS_FF_EN: 0
  # RBF: 7 nodes on [-2, 2], width 2, exponent /w^2 (docs/controller.md §2)
  RBF_NODES: 7
  RBF_CMAX: 2.0
  RBF_WIDTH: 2.0
  RBF_DIV: 1.0
  # no limits in eq. (25); every loop at the 1 ms sample
  LIM_VFLOOR: 0.0
  LIM_TILT_RAD: 0.0
  LIM_THR_MIN_N: 0.0
  LIM_THR_MAX_N: 0.0
  RATE_INNER_DIV: 1
  RATE_OUTER_DIV: 1
  # the paper's vehicle: m = 2 kg, J = diag(1.2416, 1.2416, 2.4832) kg m^2, g = 9.81 (§13.2)
  VEH_MASS_KG: 2.0
  VEH_JX: 1.2416
  VEH_JY: 1.2416
  VEH_JZ: 2.4832
  VEH_GRAV: 9.81
instances:
  - {ATT_C1_R: 2.0, ATT_C1_P: 3.0, ATT_C1_Y: 6.0, ATT_C2_R: 2.0, ATT_C2_P: 2.5, ATT_C2_Y: 2.5,
     TRIG_LAMBDA: 0.8, TRIG_MU: 0.05}   # UAV1
  - {ATT_C1_R: 6.0, ATT_C1_P: 8.0, ATT_C1_Y: 12.0, ATT_C2_R: 0.4, ATT_C2_P: 1.0, ATT_C2_Y: 0.4,
     TRIG_LAMBDA: 0.7, TRIG_MU: 0.1}    # UAV2
  - {ATT_C1_R: 4.0, ATT_C1_P: 8.0, ATT_C1_Y: 8.0, ATT_C2_R: 8.0, ATT_C2_P: 7.4, ATT_C2_Y: 8.0,
     TRIG_LAMBDA: 0.78, TRIG_MU: 0.1}   # UAV3
  - {ATT_C1_R: 8.0, ATT_C1_P: 5.0, ATT_C1_Y: 8.0, ATT_C2_R: 5.0, ATT_C2_P: 5.8, ATT_C2_Y: 5.8,
     TRIG_LAMBDA: 0.6, TRIG_MU: 0.1}    # UAV4
