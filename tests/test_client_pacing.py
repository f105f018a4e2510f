"""The clients' fixed-rate schedule, on a fake clock: no drift, no catch-up burst, an early wake-up allowed."""

from __future__ import annotations

import pytest

from flexflight.clients import pacing


class Clock:
    def __init__(self):
        self.t = 10.0
        self.slept: list[float] = []

    def monotonic(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.t += s


@pytest.fixture
def clock(monkeypatch):
    c = Clock()
    monkeypatch.setattr(pacing.time, "monotonic", c.monotonic)
    return c


def test_work_time_does_not_shift_the_schedule(clock):
    ticks = pacing.Ticker(0.02)
    for work in (0.005, 0.015, 0.0):
        clock.t += work
        ticks.wait(clock.sleep)
    assert clock.t == pytest.approx(10.06) and ticks.due == pytest.approx(10.06)


def test_a_late_tick_starts_afresh_instead_of_bursting(clock):
    ticks = pacing.Ticker(0.02)
    clock.t += 0.1  # five periods late
    ticks.wait(clock.sleep)
    assert clock.slept == [] and ticks.due == clock.t
    ticks.wait(clock.sleep)
    assert clock.slept == [pytest.approx(0.02)]  # one period from now, not four ticks at once


def test_a_sleep_that_returns_early_keeps_the_schedule(clock):
    ticks = pacing.Ticker(0.02, start=10.0)
    ticks.wait(lambda s: None)  # a stop event set: no time passed
    assert ticks.due == pytest.approx(10.02)
    ticks.wait(clock.sleep)
    assert clock.t == pytest.approx(10.04)
