schema_version: 1
kind: state_space
name: O_catI
description: 'Actuator O, Category I (paper Table I): identified detached from the wing; the nominal model
  for design.'
domain: continuous
A: [[0.0, 1.0], [0.3867, -16.99]]
B: [[0.217], [11.39]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
