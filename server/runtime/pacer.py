"""The simulation clock: how many fixed steps are due, and the loop's figures.

Sim time is locked to (scaled) wall time, never free-running: at every loop
iteration `Pacer.due` says how many steps of dt the simulation owes the wall
clock.  A late process runs the owed steps back to back (catch-up) instead of
stretching dt or skipping physics.  If it is later than `max_catchup_s` (a
machine stall), it counts an overrun, gives the excess wall time up (re-anchors)
and carries on, so one stall never turns into a long burst of fast steps.

Clocks: realtime (speed 1), scaled real time (speed X), fast (no pacing).
Lockstep (pause + step n) is the server's business: a paused loop simply does
not ask the pacer, and re-anchors it on resume.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from flexflight.server.protocol import CLOCK_FAST, CLOCK_REALTIME, CLOCKS

DEFAULT_MAX_CATCHUP_S = 0.1
# Sim may trail wall by this much before it counts as a late event.  Stalls
# between this and the catch-up bound are caught up (no sim time lost) but
# still counted, so every excursion beyond 5 ms is accounted for.
DRIFT_TOLERANCE_S = 0.005


@dataclass
class PacerCounters:
    overruns: int = 0  # stalls longer than max_catchup_s (excess wall time given up)
    catchups: int = 0  # iterations that had to run more than one step
    slipped_s: float = 0.0  # sim time given up to overruns, total
    late_events: int = 0  # times sim fell more than DRIFT_TOLERANCE_S behind wall


class Pacer:
    def __init__(
        self,
        dt_s: float,
        clock: str = CLOCK_REALTIME,
        speed: float = 1.0,
        max_catchup_s: float = DEFAULT_MAX_CATCHUP_S,
        now=time.perf_counter,
    ):
        if clock not in CLOCKS:
            raise ValueError(f"clock must be one of {', '.join(CLOCKS)}, got {clock!r}")
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number, got {speed!r}")
        if not (dt_s > 0 and max_catchup_s >= dt_s):
            raise ValueError("need dt_s > 0 and max_catchup_s >= dt_s")
        self.dt_s = dt_s
        self.fast = clock == CLOCK_FAST
        self.speed = speed
        # Steps the wall clock may owe before we call it an overrun.
        self.max_catchup_steps = max(1, int(max_catchup_s * speed / dt_s))
        self.now = now
        self.counters = PacerCounters()
        self._late_steps = max(1, int(DRIFT_TOLERANCE_S * speed / dt_s))
        self._late = False
        self.anchor()

    def anchor(self) -> None:
        """Start counting from now: sim and wall agree at this instant."""
        self._wall0 = self.now()
        self._steps = 0  # steps done since the anchor

    def due(self) -> int:
        """Steps owed to the wall clock now (0 if early). Fast clock: always 1."""
        if self.fast:
            return 1
        owed = self._owed(self.now())
        behind = owed - 1  # steps beyond the one due now
        if behind > self._late_steps and not self._late:
            self.counters.late_events += 1  # once per excursion, not per iteration
        self._late = behind > self._late_steps
        if owed > self.max_catchup_steps:
            # Stall beyond the bound: count it, give the excess up, run one step.
            self.counters.overruns += 1
            self.counters.slipped_s += (owed - 1) * self.dt_s
            self._wall0 += (owed - 1) * self.dt_s / self.speed
            owed = 1
        if owed > 1:
            self.counters.catchups += 1
        return max(owed, 0)

    def advance(self, n_steps: int) -> None:
        """Record steps done (sim time moved by n_steps * dt)."""
        self._steps += n_steps

    def seconds_to_next(self) -> float:
        """Wall seconds until the next step is due (0 for the fast clock)."""
        if self.fast:
            return 0.0
        due_at = self._wall0 + (self._steps + 1) * self.dt_s / self.speed
        return max(0.0, due_at - self.now())

    def sim_minus_wall_s(self) -> float:
        """Sim time ahead (+) or behind (-) scaled wall time since the anchor."""
        if self.fast:
            return 0.0
        return self._steps * self.dt_s - (self.now() - self._wall0) * self.speed

    def _owed(self, now: float) -> int:
        # Small epsilon so a step due "exactly now" is not lost to rounding.
        return int((now - self._wall0) * self.speed / self.dt_s + 1e-9) - self._steps


def sleep_s(seconds: float) -> None:
    """Sleep without oversleeping the next step by much: the kernel's timer
    slack is ~50-100 us, small against a 1 ms step, so plain sleep is enough
    and leaves the CPU to zenoh and other processes (no spinning)."""
    if seconds > 0:
        time.sleep(seconds)


class WorkStats:
    """Loop work time per step over a window (cleared by `summary`)."""

    def __init__(self) -> None:
        self._samples: list[float] = []
        self.max_all_s = 0.0

    def add(self, seconds: float) -> None:
        self._samples.append(seconds)
        if seconds > self.max_all_s:
            self.max_all_s = seconds

    def summary(self) -> dict[str, float]:
        """p50/p99/max in microseconds over the window, then start a new window."""
        samples, self._samples = sorted(self._samples), []
        if not samples:
            return {"p50": 0.0, "p99": 0.0, "max": 0.0, "n": 0}
        n = len(samples)

        def pct(q: float) -> float:
            return round(samples[min(n - 1, int(q * n))] * 1e6, 1)

        return {"p50": pct(0.50), "p99": pct(0.99), "max": round(samples[-1] * 1e6, 1), "n": n}


class RateMeter:
    """Achieved steps per wall second over the last window."""

    def __init__(self, now=time.perf_counter) -> None:
        self.now = now
        self._t0 = now()
        self._steps0 = 0
        self.max_abs_drift_s = 0.0  # largest |sim - wall| seen in the window

    def note_drift(self, drift_s: float) -> None:
        if abs(drift_s) > self.max_abs_drift_s:
            self.max_abs_drift_s = abs(drift_s)

    def window(self, total_steps: int) -> tuple[float, float, float]:
        """(steps per second, window length s, max |drift| s) since the last call."""
        t = self.now()
        span = t - self._t0
        rate = (total_steps - self._steps0) / span if span > 0 else 0.0
        drift = self.max_abs_drift_s
        self._t0, self._steps0, self.max_abs_drift_s = t, total_steps, 0.0
        return rate, span, drift
