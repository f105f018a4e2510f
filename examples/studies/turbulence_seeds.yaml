# Moderate Dryden turbulence over 16 seeds for C2 and C3 (the same seeds: common random numbers),
# 20 s each: the per-member std (the RMS about the mean) of n_z and cockpit pitch rate, C2 vs C3.
format: flexflight-ensemble/1
vehicle: waszak_schmidt_b1
duration: 20 s
rate: 1000 Hz
record: 100 Hz
keep: summary
fields: [nz_g, q_cockpit_radps, eta.1, alpha_rad, wind_body_mps.w]
defaults: {turbulence: {model: dryden, severity: moderate}}
grid:
  variant: [C2, C3]
  seed: {from: 1, count: 16}
