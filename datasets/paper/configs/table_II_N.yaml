schema_version: 1
kind: design_config
name: table_II_N
description: Weights that regenerate Table II, actuator N (../shared/paper/design-weights.md).
lqi:
  q: [200.0, 0.0, 0.0009]
  r: 1.0
kalman:
  qn: [50000.0, 50000.0]
  rn: 1.0
uie:
  qd: 4000000000.0
  rd: 1.0
  tau: 0.01
