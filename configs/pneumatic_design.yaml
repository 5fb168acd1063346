schema_version: 1
kind: design_config
name: pneumatic_uie_lqg
description: Weights for the UIE-LQG of the pneumatic cylinder, designed on its linearization at half
  stroke (states mm, mm/s, bar, bar). tau = 1 ms is the paper's G_f; the paper's own weights are not printed.
lqi:
  q: [0.1, 0.0, 0.0, 0.0, 1.0]
  r: 1.0
kalman:
  qn: 50000.0
  rn: 1.0
uie:
  qd: 10000.0
  rd: 1.0
  tau: 0.001
