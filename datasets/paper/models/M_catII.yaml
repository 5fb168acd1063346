schema_version: 1
kind: state_space
name: M_catII
description: 'Actuator M, Category II (paper Table I): identified mounted on the wing; the ''actual''
  plant in simulation.'
domain: continuous
A: [[0.0, 1.0], [2.35, -40.27]]
B: [[0.007], [31.53]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
