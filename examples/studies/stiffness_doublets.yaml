# Elevator doublets over stiffness and amplitude, plus a Monte Carlo of mass and damping.
format: flexflight-ensemble/1
vehicle: waszak_schmidt_b1
duration: 9 s
rate: 1000 Hz
record: 100 Hz
keep: all
fields: [omega_body_radps.q, q_cockpit_radps, alpha_rad, nz_g, eta.1, controls.elevator_rad]
output: {format: npz, plots: [q_cockpit_radps, nz_g]}
defaults: {variant: C2, maneuver: elevator_doublet}
members:
  - {name: C2 baseline}
  - {name: C2 pitch-rate kick, initial: {omega_body_radps.q: 1 deg/s}, maneuver: elevator_3211}
grid:
  stiffness: {from: 0.5, to: 1.5, count: 5}
  amplitude: [0.5, 1.0, 2.0]
sample:
  count: 16
  seed: 7
  mass: {uniform: [0.9, 1.1]}
  damping: {normal: [1.0, 0.2]}
