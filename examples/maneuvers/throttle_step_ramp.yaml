# Throttle step then an elevator ramp, in real time (phugoid excitation).
name: throttle step and elevator ramp
clock: realtime
command_rate: 50 Hz
segments:
  - {type: hold, duration: 1 s}
  - {type: step, channel: throttle, amplitude: 0.05, duration: 4 s}
  - {type: ramp, channel: elevator, from: 0 deg, to: -0.5 deg, duration: 3 s}
  - {type: hold, duration: 2 s}
