# Trim held in light turbulence, then the regulation's 1-cos design gust: the elastic response.
name: gust encounter
description: light Dryden turbulence from the start, a 100 ft design gust at 2 s, 6 s in all
clock: lockstep
command_rate: 100 Hz
segments:
  - {type: step, channel: elevator, amplitude: 0 deg, duration: 6 s}   # stick held at trim
wind:
  - {at: 0 s, turbulence: {model: dryden, severity: light, seed: 1}}
  - {at: 2 s, gust: {gradient_m: 30.48, amplitude_mps: design, axis: vertical}}
