schema_version: 1
kind: state_space
name: O_catII
description: 'Actuator O, Category II (paper Table I): identified mounted on the wing; the ''actual''
  plant in simulation.'
domain: continuous
A: [[0.0, 1.0], [0.15, -19.33]]
B: [[0.2], [8.55]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
