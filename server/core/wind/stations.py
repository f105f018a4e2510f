"""Gust penetration: each gust station sees the air where it is.

A vehicle's gust stations are body-x positions x_i (m, forward of the CG)
with shares S[i, r]: the part of generalized-force row r's alpha (and beta)
terms that station i carries (each row's shares sum to 1).  The air is a
frozen field met at the airspeed V (Taylor's hypothesis), so station i sees
the air the foremost station ("nose", x_0 = max x_i) saw

    tau_i = (x_0 - x_i) / V                                       seconds ago,

and a discrete gust entered by the nose at s_0 reaches station i at
s_i = s_0 - (x_0 - x_i).  Air data (alpha, beta, V, qbar) use the wind at the
reference point (the CG, x = 0, delay x_0 / V); each row's alpha and beta
terms get the stations' difference from it, small-angle:

    d_alpha_r = -sum_i S[i, r] (w_g,i - w_g,cg) / V
    Q_r += qbar S_ref F[r, alpha] d_alpha_r

so with one station, or a uniform gust, nothing changes.  Shares may be
negative (a tail's share of a pitching moment); each row's sum to 1.  Only
the alpha terms are distributed: a lateral gust reaches the beta terms
through the CG's beta (a fin's share of them is not the same as its share
of the alpha terms, and the files give only the latter).

Turbulence at the nose is kept in a ring buffer of past steps (`push`) and
read back at each station's delay with linear interpolation between steps.
"""

from __future__ import annotations

import math

import numpy as np

from flexflight.server.core.jit import kernel


def buffer_length(x_stations: np.ndarray, min_airspeed: float, dt: float) -> int:
    """Steps of history the longest delay needs at the slowest airspeed (power of two)."""
    span = float(np.max(x_stations)) - min(float(np.min(x_stations)), 0.0) if len(x_stations) else 0.0
    steps = int(math.ceil(span / (min_airspeed * dt))) + 3
    return 1 << max(2, (steps - 1).bit_length())


def check_stations(x_stations: np.ndarray, shares: np.ndarray, n_rows: int, where: str = "gust_stations") -> None:
    """Shapes finite, each row's shares summing to 1 (or 0 for a row the stations leave out)."""
    x_stations = np.asarray(x_stations, dtype=float)
    shares = np.asarray(shares, dtype=float)
    if x_stations.ndim != 1 or x_stations.size < 1:
        raise ValueError(f"{where}: need at least one station")
    if shares.shape != (x_stations.size, n_rows):
        raise ValueError(f"{where}: shares must be {x_stations.size} stations x {n_rows} rows, got {shares.shape}")
    if not (np.all(np.isfinite(x_stations)) and np.all(np.isfinite(shares))):
        raise ValueError(f"{where}: positions and shares must be finite")
    sums = shares.sum(axis=0)
    bad = np.nonzero((np.abs(sums - 1.0) > 1e-6) & (np.abs(sums) > 1e-12))[0]
    if bad.size:
        raise ValueError(f"{where}: the shares of row {int(bad[0])} sum to {sums[bad[0]]:.6g}, not 1")


@kernel
def push(buf, head, sample0, sample1, sample2):
    """Write the newest nose sample; returns the new head index (buf length a power of two)."""
    h = (head + 1) & (buf.shape[0] - 1)
    buf[h, 0] = sample0
    buf[h, 1] = sample1
    buf[h, 2] = sample2
    return h


@kernel
def delayed(buf, head, delay_steps, comp):
    """The nose sample delay_steps (float, >= 0) ago, linear between steps; clamped to the buffer."""
    mask = buf.shape[0] - 1
    d = min(max(delay_steps, 0.0), float(buf.shape[0] - 2))
    k = int(math.floor(d))
    f = d - k
    a = buf[(head - k) & mask, comp]
    b = buf[(head - k - 1) & mask, comp]
    return a + f * (b - a)


@kernel
def row_increments(w_station, w_cg, shares, airspeed, d_alpha):
    """d_alpha_r of the module docstring from each station's body w_g (m/s)."""
    n_st, n_rows = shares.shape
    inv_v = 1.0 / airspeed
    for r in range(n_rows):
        da = 0.0
        for i in range(n_st):
            da += shares[i, r] * (w_station[i] - w_cg)
        d_alpha[r] = -da * inv_v
