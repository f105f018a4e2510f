# 3-2-1-1 on the elevator: a classic identification input.
name: elevator 3-2-1-1
clock: lockstep
command_rate: 100 Hz
settle: 1 s
segments:
  - {type: "3211", channel: elevator, amplitude: 0.5 deg, unit_time: 0.4 s}
  - {type: hold, duration: 5 s}
