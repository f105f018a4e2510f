# Logarithmic elevator sweep 0.1-4 Hz: q_cockpit/elevator frequency response
# across the short period and the first elastic modes (2.0-3.5 Hz).
name: elevator log sweep
clock: lockstep
command_rate: 200 Hz
settle: 1 s
segments:
  - {type: sweep, channel: elevator, amplitude: 0.25 deg, f0: 0.1 Hz, f1: 4 Hz, duration: 40 s, spacing: log}
  - {type: hold, duration: 2 s}
