schema_version: 1
kind: state_space
name: N_catII
description: 'Actuator N, Category II (paper Table I): identified mounted on the wing; the ''actual''
  plant in simulation.'
domain: continuous
A: [[0.0, 1.0], [0.37, -39.34]]
B: [[0.004], [24.4]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
