# Elevator doublet from trim: the short-period response in a few seconds.
name: elevator doublet
description: 1 deg elevator doublet (1 s + 1 s), then 6 s free response
clock: lockstep
command_rate: 100 Hz
settle: 1 s
segments:
  - {type: doublet, channel: elevator, amplitude: 1 deg, duration: 2 s}
  - {type: hold, duration: 6 s}
