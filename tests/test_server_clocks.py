"""The server's clocks, checked both ways: `--clock fast` well above real time, `--speed X` near X.

Sim time over the server's own publication times (`wall_time` in each
state), over a window of a few seconds: no client-side latency in the
ratio.  The margins are generous because the test machines are shared and
loaded: a paced server can only lose time to stalls (the catch-up bound
drops what it cannot make up), so the tolerance below X is wider than above.
"""

from __future__ import annotations

import time

import pytest

from flexflight.server import protocol as P

pytestmark = pytest.mark.timeout(180)
WINDOW_S = 3.0
FAST_BOUND = 5.0  # x real time; an idle machine runs the B-1 fast clock far above this


def sim_rate(client, window_s: float = WINDOW_S) -> float:
    """Sim seconds per wall second between two states window_s apart (server clock stamps)."""
    states = client.subscribe_state()
    first = states.get(10.0)
    time.sleep(window_s)
    states.drain()
    last = states.get(10.0)
    assert last["status"] == first["status"] == P.STATUS_RUNNING
    return (last["t"] - first["t"]) / (last["wall_time"] - first["wall_time"])


@pytest.fixture(scope="module")
def clocks(module_server_process):
    handles = {
        "fast": module_server_process("--clock", "fast", "--publish-every", "50", name="fast", wait=False),
        0.25: module_server_process("--speed", "0.25", name="quarter", wait=False),
        2.0: module_server_process("--speed", "2", name="double", wait=False),
    }
    for h in handles.values():
        h.wait_ready()
    return handles


def test_fast_clock_runs_well_above_real_time(clocks):
    with clocks["fast"].client() as c:
        info = c.info()
        rate = sim_rate(c)
    assert info["clock"] == P.CLOCK_FAST and info["state_rate_hz"] == 20.0
    print(f"fast clock: {rate:.1f} x real time")
    assert rate > FAST_BOUND, rate


@pytest.mark.parametrize("speed", [0.25, 2.0])
def test_scaled_clock_runs_at_its_speed(clocks, speed):
    with clocks[speed].client() as c:
        rate = sim_rate(c)
    print(f"--speed {speed:g}: {rate:.3f} x real time")
    assert speed * 0.85 < rate < speed * 1.05, rate
