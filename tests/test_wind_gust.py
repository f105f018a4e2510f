"""The 1-cos gust of 14 CFR 25.341(a) and gust penetration (delays at the stations)."""

import math

import numpy as np
import pytest

from flexflight.server.core.atmosphere import RHO0, atmosphere
from flexflight.server.core.wind import gust, stations

FT = 0.3048


def test_shape_amplitude_and_length():
    h, u = 100.0, 12.0
    s = np.linspace(-50.0, 2 * h + 50.0, 4001)
    g = np.array([gust.one_minus_cos(v, h, u) for v in s])
    assert np.all(g[(s < 0) | (s > 2 * h)] == 0.0)  # zero outside 0 <= s <= 2H
    assert math.isclose(gust.one_minus_cos(h, h, u), u)  # peak U_ds at s = H
    assert gust.one_minus_cos(0.0, h, u) == 0.0 and abs(gust.one_minus_cos(2 * h, h, u)) < 1e-12
    inside = (s >= 0) & (s <= 2 * h)
    assert np.allclose(g[inside], 0.5 * u * (1 - np.cos(np.pi * s[inside] / h)))
    assert math.isclose(np.trapezoid(g, s), u * h, rel_tol=1e-5)  # area U_ds H
    assert np.allclose(g[inside], g[inside][::-1], atol=1e-9)  # symmetric about s = H


def test_design_gust_of_the_regulation():
    # 25.341(a)(5)(i): 56 ft/s EAS at sea level, 44 at 15,000 ft, 26 at 50,000 ft; (a)(4) (H/350)^(1/6).
    assert math.isclose(gust.reference_gust_eas(0.0), 56 * FT)
    assert math.isclose(gust.reference_gust_eas(15000 * FT), 44 * FT)
    assert math.isclose(gust.reference_gust_eas(7500 * FT), 50 * FT)
    assert math.isclose(gust.reference_gust_eas(50000 * FT), 26 * FT)
    assert math.isclose(gust.reference_gust_eas(0.0, at_vd=True), 28 * FT)
    assert math.isclose(gust.design_amplitude_tas(350 * FT, 0.0), 56 * FT, rel_tol=1e-9)
    assert math.isclose(gust.design_amplitude_tas(30 * FT, 0.0), 56 * FT * (30 / 350) ** (1 / 6), rel_tol=1e-9)
    assert math.isclose(gust.design_amplitude_tas(350 * FT, 0.0, fg=0.5), 28 * FT, rel_tol=1e-9)
    rho = atmosphere(15000 * FT)[2]
    assert math.isclose(gust.design_amplitude_tas(350 * FT, 15000 * FT), 44 * FT * math.sqrt(RHO0 / rho))


@pytest.mark.parametrize("h", [20 * FT, 400 * FT, float("nan")])
def test_gradient_out_of_range_refused(h):
    with pytest.raises(ValueError, match="30..350 ft"):
        gust.design_amplitude_tas(h, 0.0)


def test_penetration_delay_within_one_step():
    """A gust front met by the nose reaches a station dx behind it dx/V later (within one step)."""
    dt, airspeed = 1e-3, 137.0
    x = np.array([24.0, 3.0, -19.5])  # nose, wing, tail (m, forward of the CG)
    n = stations.buffer_length(x, 40.0, dt)
    buf = np.zeros((n, 3))
    head = 0
    first = {}
    for k in range(2000):
        head = stations.push(buf, head, 0.0, 0.0, 1.0 if k >= 100 else 0.0)  # front at the nose at step 100
        for i, xi in enumerate(x):
            w = stations.delayed(buf, head, (x[0] - xi) / (airspeed * dt), 2)
            if w > 0.0 and i not in first:
                first[i] = k
    for i, xi in enumerate(x):
        expected = 100 + (x[0] - xi) / (airspeed * dt)
        assert abs(first[i] - expected) <= 1.0, (i, first[i], expected)


def test_delayed_interpolates_a_ramp_exactly():
    buf = np.zeros((64, 3))
    head = 0
    for k in range(40):
        head = stations.push(buf, head, float(k), 0.0, 0.0)
    assert stations.delayed(buf, head, 0.0, 0) == 39.0
    assert math.isclose(stations.delayed(buf, head, 7.25, 0), 39.0 - 7.25)


def test_row_increments():
    shares = np.array([[0.7, 0.0, 1.5], [0.3, 1.0, -0.5]])  # 2 stations x 3 rows
    da = np.zeros(3)
    stations.row_increments(np.array([2.0, 2.0]), 2.0, shares, 100.0, da)
    assert np.all(da == 0.0)  # uniform air: air data has it all
    stations.row_increments(np.array([3.0, 1.0]), 1.0, shares, 100.0, da)
    assert np.allclose(da, -np.array([0.7 * 2.0, 0.0, 1.5 * 2.0]) / 100.0)


def test_station_validation():
    stations.check_stations(np.array([1.0, -2.0]), np.array([[0.5, 0.0], [0.5, 0.0]]), 2)
    with pytest.raises(ValueError, match="row 0 sum to 0.9"):
        stations.check_stations(np.array([1.0, -2.0]), np.array([[0.5, 0.0], [0.4, 0.0]]), 2)
    with pytest.raises(ValueError, match="2 stations x 3 rows"):
        stations.check_stations(np.array([1.0, -2.0]), np.ones((2, 2)) / 2, 3)
