"""The recorder logs the air: wind/ned and the cockpit load factor, read back from a real .rrd."""

from __future__ import annotations

import math

import numpy as np

from flexflight.clients.record.rrdfile import entity_paths, read_scalars
from tests.test_record_log import make_state, record


def test_wind_and_cockpit_load_factor_are_recorded(tmp_path):
    states = []
    for k in range(600):
        s = make_state(k)
        s["wind_ned_mps"] = [1.0, -2.0, -3.0 * math.sin(0.01 * k)]
        s["sensors"]["nz_cockpit_g"] = 1.0 + 0.1 * math.sin(0.02 * k)
        states.append(s)
    path = tmp_path / "windy.rrd"
    record(path, states)
    assert {"wind/ned", "sensors/nz_cockpit_g"} <= entity_paths(path)
    data = read_scalars(path)
    _, wind = data["wind/ned"]
    np.testing.assert_array_equal(wind, np.array([s["wind_ned_mps"] for s in states]))
    _, nzc = data["sensors/nz_cockpit_g"]
    np.testing.assert_array_equal(nzc[:, 0], [s["sensors"]["nz_cockpit_g"] for s in states])


def test_states_without_wind_are_still_air(tmp_path):
    path = tmp_path / "old.rrd"
    record(path, [make_state(k) for k in range(50)])
    _, wind = read_scalars(path)["wind/ned"]
    assert np.all(wind == 0.0) and len(wind) == 50
