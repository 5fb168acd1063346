# The wind-tunnel scenario (paper Section V, Appendix B) in simulation: `atbmw simulate
# --scenario wind-tunnel` and the paper stage `wind-tunnel` (Tables VII and VIII) read this file.
# The paper prints no load model; every number below is an ASSUMPTION with its reasoning.
# None of them is fitted to Table VII or VIII. Units: SI unless the name says mm.
kind: wind_tunnel_scenario
description: >-
  Category II plant per actuator; quasi-steady aerodynamic load at the input channel,
  d_j(t) = -share_j q S C_L(t) ramp(t) / force_per_volt [V], C_L(t) = a alpha + 2 a h(t)/c
  (thin-airfoil lift of angle of attack and camber), h(t) = camber_change_mm m(t) + h_flap(t);
  0.1 mm positioning precision as a quantizer with a random grid offset per run.

# Group 2 of the paper: 20 m/s, 8 deg angle of attack, room temperature. Group 1 is wind_speed 0.
wind_speed: 20.0
angle_of_attack_deg: 8.0
# Air at 20 deg C and 1013 hPa ("room temperature"): rho = p / (R T) = 101325 / (287.05 * 293.15).
air_density: 1.204
# Wing section of the prototype (paper Section II): chord 591 mm at zero camber, span 150 mm.
chord: 0.591
span: 0.150
# Section lift slope of thin-airfoil theory, 2 pi per radian: the 150 mm section spans the test
# duct, so no finite-wing correction. At 8 deg it gives C_L0 = 0.877.
lift_slope: 6.283185307179586
# Camber change of the full high-lift shape: B's largest extension in the Fig. 4 reconstruction
# (8 mm), taken as camber height with a lever ratio of 1. Thin-airfoil camber lift 4 pi h / c
# then adds Delta C_L = 0.170 at full morphing (m = 1).
camber_change_mm: 8.0
# Case 2: N and O flap the trailing edge as 2 sin(2 pi 0.1 t) mm. Fig. 10 shows three lift
# peaks while the lift rises; a 10 s period puts three in B's 30 s motion. The amplitude is a
# quarter of B's Case 2 extension of 6 mm, rounded: Delta C_L = +-0.042.
flap_amplitude_mm: 2.0
flap_frequency_hz: 0.1
# Share of the section lift carried by each active strut: equal among the five actuated struts,
# the passive struts' share neglected (an upper bound of each actuator's load).
strut_share: {B: 0.2, L: 0.2, M: 0.2, N: 0.2, O: 0.2}
# Force constant of the electric ball-screw miniature linear actuators (the paper does not name
# them): 50 N stall force at a 12 V rating, typical of 10-20 mm stroke miniature actuators.
# With q S = 21.3 N the 8 deg load is -1.07 V per strut and full morphing adds -0.17 V.
force_per_volt: 4.166666666666667
# The load fades in over the first 2 s (minimum jerk) while every actuator still rests (the
# first high-lift motion starts at 5 s): the simulated loop starts from rest, the tunnel was
# already running in the experiment, and a step at t = 0 would be an artefact.
wind_ramp_s: 2.0
# Appendix B: 0.1 mm linear positioning precision claimed by the manufacturer. Modelled as a
# quantizer of the measured position whose grid offset from the wing's zero is uniform in
# [-0.05, 0.05) mm, drawn anew for every run (the actuator is re-homed to within its precision).
precision_mm: 0.1
# The manufacturer's precision read as a random position error per reading, uniform over one
# step: standard deviation q / sqrt(12) = 0.0289 mm, applied as white (Gaussian) dither before the
# quantizer (the motor drive's PWM ripple and the sensor's own noise dither the hardware's reading).
# It also makes the quantizer's error nearly independent of the signal. Without it (0.0) the
# quantized loops settle into deterministic limit cycles; see the README for both results.
noise_std_mm: 0.028867513459481287
# run_seed = base_seed + 100 i_actuator + 10 i_test + repeat (i: index in B, L, M, N, O and in
# A, B, C); Groups 1 and 2 of one repeat share it.
base_seed: 16000
