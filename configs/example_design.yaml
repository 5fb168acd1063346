schema_version: 1
kind: design_config
name: table_II_B
description: Weights that regenerate Table II, actuator B (../shared/paper/design-weights.md).
lqi:
  q: [350.0, 0.0, 0.0009]
  r: 1.0
kalman:
  qn: [50000.0, 50000.0]
  rn: 1.0
uie:
  qd: 200000000.0
  rd: 1.0
  tau: 0.01
