schema_version: 1
kind: design_config
name: table_V_L
description: 'Weights that regenerate Table V, actuator L (../shared/paper/design-weights.md). q_d is
  3.16e10, not the 3.2e10 of design-weights.md: 3.2e10 gives K_d = 37.65, 0.65 % above the printed 37.41
  and outside the 0.5 % gate; 3.16e10 gives 37.42.'
lqi:
  q: [280.0, 0.0, 0.0009]
  r: 1.0
kalman:
  qn: [50000.0, 50000.0]
  rn: 1.0
uie:
  qd: 31600000000.0
  rd: 1.0
  tau: 0.01
