schema_version: 1
kind: state_space
name: L_catI
description: 'Actuator L, Category I (paper Table I): identified detached from the wing; the nominal model
  for design.'
domain: continuous
A: [[0.0, 1.0], [0.0251, -24.85]]
B: [[0.036], [25.27]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
