schema_version: 1
kind: pneumatic_cylinder
name: pneumatic_cylinder
description: Nonlinear double-acting pneumatic cylinder with a proportional valve (paper Section IV; model
  form of Richer & Hurmuzlu 2000, orifice law ISO 6358). The paper's own parameters (its ref. [49]) are
  not printed; these are typical values, each with its source.
parameters:
  bore: 0.032
  rod_diameter: 0.012
  double_rod: true
  stroke: 0.15
  mass: 1.0
  viscous_friction: 50.0
  supply_pressure: 700000.0
  atmospheric_pressure: 101300.0
  null_pressure: 330000.0
  temperature: 293.0
  gas_constant: 287.0
  polytropic_index: 1.4
  dead_volume_a: 5.0e-06
  dead_volume_b: 3.0e-05
  valve_max_area: 1.0e-05
  valve_leakage: 0.03
  max_voltage: 10.0
  critical_pressure_ratio: 0.528
  root_band: 0.01
references:
  bore: 32 mm, an ISO 15552 size (e.g. Festo DSBC-32, SMC CP96 32)
  rod_diameter: 12 mm, the ISO 15552 rod of a 32 mm bore
  double_rod: through-rod, so equal chamber pressures at half stroke are an equilibrium (the paper's operating
    point)
  stroke: 150 mm, paper Section IV
  mass: 1 kg moving mass, assumed (typical laboratory payload)
  viscous_friction: 50 N s/m, assumed; the usual order for small cylinders (Richer & Hurmuzlu 2000 report
    tens of N s/m)
  supply_pressure: 7 bar absolute (6 bar gauge shop air)
  atmospheric_pressure: 1.013 bar
  null_pressure: 3.3e5 Pa, the paper's linearization pressure
  temperature: 293 K
  gas_constant: 287 J/(kg K), air
  polytropic_index: 1.4 adiabatic charging/discharging, Richer & Hurmuzlu 2000
  dead_volume_a: 5 cm^3, port and cushion, valve mounted at port a
  dead_volume_b: 30 cm^3, port plus about 2 m of 4 mm tubing to port b
  valve_max_area: 10 mm^2 effective area at 10 V, the order of 1/8-inch proportional spool valves (e.g.
    Festo MPYE-5-1/8)
  valve_leakage: 3 % null leakage of an underlapped spool (Merritt 1967)
  max_voltage: valve command +/-10 V
  critical_pressure_ratio: 0.528, ISO 6358 / Sanville 1971 for air
  root_band: numerical regularisation of the orifice law at equal pressures
initial_position_mm: 75.0
