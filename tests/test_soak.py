"""Issue 6, soak: the server at 1 kHz with a recorder and a scripted client attached.

CI runs 60 s (part of the default `python -m pytest -q`); the documented
10-minute run is `python -m server.soak --minutes 10` (or this test with
FLEXFLIGHT_SOAK_SECONDS=600).  Criteria and figures: server/soak.py.
"""

from __future__ import annotations

import os

import pytest

from server.soak import check, report, run_soak

SOAK_S = float(os.environ.get("FLEXFLIGHT_SOAK_SECONDS", "60"))

pytestmark = [pytest.mark.slow, pytest.mark.timeout(SOAK_S + 240)]


def test_soak_memory_flat_no_overrun_beyond_platform_sim_locked_to_wall(tmp_path):
    figures = run_soak(SOAK_S, workdir=str(tmp_path / "soak"), log=lambda line: print(line, flush=True))
    print("\n" + report(figures))
    failed = check(figures)
    assert not failed, failed
    assert figures["scripts_run"] >= 2 and figures["recording_mib"] > 1.0
