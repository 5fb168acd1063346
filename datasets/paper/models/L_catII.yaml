schema_version: 1
kind: state_space
name: L_catII
description: 'Actuator L, Category II (paper Table I): identified mounted on the wing; the ''actual''
  plant in simulation.'
domain: continuous
A: [[0.0, 1.0], [3.34, -56.18]]
B: [[0.048], [47.08]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
