schema_version: 1
kind: state_space
name: M_catI
description: 'Actuator M, Category I (paper Table I): identified detached from the wing; the nominal model
  for design.'
domain: continuous
A: [[0.0, 1.0], [0.0455, -23.65]]
B: [[0.032], [19.11]]
C: [[1.0, 0.0]]
D: [[0.0]]
input:
  name: voltage
  unit: V
output:
  name: displacement
  unit: mm
