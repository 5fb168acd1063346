schema_version: 1
kind: state_space
name: B_catII
description: 'Actuator B, Category II (paper Table I): identified mounted on the wing; the ''actual''
  plant in simulation.'
domain: continuous
A: [[0.0, 1.0], [5.49, -59.61]]
B: [[0.113], [26.7]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
