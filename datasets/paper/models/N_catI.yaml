schema_version: 1
kind: state_space
name: N_catI
description: 'Actuator N, Category I (paper Table I): identified detached from the wing; the nominal model
  for design.'
domain: continuous
A: [[0.0, 1.0], [0.4543, -27.95]]
B: [[0.138], [23.39]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
