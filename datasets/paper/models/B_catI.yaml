schema_version: 1
kind: state_space
name: B_catI
description: 'Actuator B, Category I (paper Table I): identified detached from the wing; the nominal model
  for design.'
domain: continuous
A: [[0.0, 1.0], [0.0006, -14.75]]
B: [[0.099], [11.36]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
