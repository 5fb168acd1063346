# The advanced wing's strut actuator: a lead screw, 40/(s (0.02 s + 1)) mm/V (relative degree 2).
# Illustrative, as the wing that uses it.
schema_version: 1
kind: zpk
name: lead_screw
description: lead-screw strut actuator, 40/(s (0.02 s + 1)) mm/V (illustrative)
poles: [0, -50]
zeros: []
gain: 2000
input: {name: voltage, unit: V}
output: {name: stroke, unit: mm}
