"""A built-in pilot: McRuer's crossover model flying the compensatory task.

Near crossover the pilot adapts so that pilot x airplane ~ w_c e^{-tau s}/s
(McRuer & Krendel, "Mathematical Models of Human Pilot Behavior",
AGARDograph 188, 1974).  The pilot is the quasi-linear describing function

    Y_p(s) = K_p e^{-tau_e s} (T_L s + 1) / (T_I s + 1)          (AGARD-AG-188, eq. 2-5)

acting on the displayed error e = theta_c - theta (deg), plus a remnant: white
Gaussian noise (from the seed) through a first-order filter at
`remnant_cutoff_hz`, with standard deviation `remnant` (stick units).  The
output is the pitch command in [-1, 1] (+ pull) *after* the stick shaping
(the model moves the shaped command directly, so deadband and expo do not
change its gain).  Discrete at the command rate: lead-lag by Tustin's rule,
the delay as a whole number of command periods.

The defaults are one fixed pilot: gain 0.08 stick/deg (crossover about 2..3 rad/s on
the B-1 model's C2 variant; |theta/stick| ~ 20 deg at 2 rad/s with 10 deg of
elevator authority), tau_e = 0.25 s, a small lead.  The same pilot flies C1,
C2 and C3 unchanged; that is the point of the comparison.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, fields, replace

import numpy as np

MODELS = ("crossover",)


class PilotModelError(ValueError):
    pass


@dataclass(frozen=True)
class CrossoverParams:
    gain: float = 0.08  # stick units per deg of error
    delay_s: float = 0.25  # effective time delay tau_e
    lead_s: float = 0.4  # T_L
    lag_s: float = 0.1  # T_I
    remnant: float = 0.01  # remnant standard deviation, stick units
    remnant_cutoff_hz: float = 2.0


def parse_overrides(text: str | None, base: CrossoverParams | None = None) -> CrossoverParams:
    """'gain=0.06,delay_s=0.3' -> CrossoverParams; one-line errors naming the key."""
    p = base or CrossoverParams()
    if not text:
        return p
    names = {f.name for f in fields(CrossoverParams)}
    values = {}
    for part in text.split(","):
        key, sep, val = part.partition("=")
        key = key.strip()
        if not sep or key not in names:
            raise PilotModelError(f"--pilot-param: expected NAME=VALUE with NAME one of {sorted(names)}, got {part!r}")
        try:
            v = float(val)
        except ValueError:
            raise PilotModelError(f"--pilot-param {key}: not a number: {val!r}") from None
        if not math.isfinite(v) or v < 0:
            raise PilotModelError(f"--pilot-param {key}: must be finite and >= 0, got {val!r}")
        values[key] = v
    return replace(p, **values)


class CrossoverPilot:
    def __init__(self, params: CrossoverParams, dt_s: float, seed: int):
        self.p = params
        self.dt = dt_s
        self.n_delay = max(0, round(params.delay_s / dt_s))
        self.buffer: collections.deque = collections.deque([0.0] * self.n_delay, maxlen=self.n_delay + 1)
        # Tustin: (T_L s + 1)/(T_I s + 1), s = (2/dt)(z-1)/(z+1)
        a, b = 2.0 * params.lead_s / dt_s, 2.0 * params.lag_s / dt_s
        self.b0, self.b1 = (a + 1.0) / (b + 1.0), (1.0 - a) / (b + 1.0)
        self.a1 = (1.0 - b) / (b + 1.0)
        self.x_prev = 0.0
        self.y_prev = 0.0
        self.rng = np.random.default_rng(seed + 7919)  # its own stream: remnant independent of the target's phases
        self.remnant_alpha = 1.0 - math.exp(-2.0 * math.pi * params.remnant_cutoff_hz * dt_s)
        # scale white noise so the filtered remnant has the asked standard deviation
        self.remnant_scale = params.remnant * math.sqrt((2.0 - self.remnant_alpha) / self.remnant_alpha)
        self.remnant_state = 0.0

    def update(self, error_deg: float) -> float:
        """One command period: displayed error (deg) -> pitch command in [-1, 1]."""
        x = self.p.gain * error_deg
        y = self.b0 * x + self.b1 * self.x_prev - self.a1 * self.y_prev
        self.x_prev, self.y_prev = x, y
        self.buffer.append(y)
        delayed = self.buffer.popleft() if self.n_delay else self.buffer.pop()
        noise = self.rng.standard_normal() * self.remnant_scale
        self.remnant_state += self.remnant_alpha * (noise - self.remnant_state)
        out = delayed + (self.remnant_state if self.p.remnant > 0 else 0.0)
        return -1.0 if out < -1.0 else 1.0 if out > 1.0 else out
