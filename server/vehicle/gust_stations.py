"""The `gust_stations` section of a vehicle file: where the aerodynamics sits along x.

    gust_stations:
      x: {value: [x_1, ..., x_n], unit: m}     # body x of each station, forward of the CG
      shares:                                  # per generalized-force row: each station's
        Z: [s_1, ..., s_n]                     # share of the row's alpha terms, summing
        M: [...]                               # to 1; a row left out follows the CG
        eta_1: [...]

Used by gust penetration (server.core.wind.stations).  Without the section
the whole airframe meets the gust at once (uniform).
"""

from __future__ import annotations

import numpy as np

from flexflight.server.core.params import ROW_NAMES_RIGID
from flexflight.server.core.wind.stations import check_stations


def read_gust_stations(sec, n_modes: int):
    """(x_m (n,), shares (n, 6 + N)) or None; errors name the file and key."""
    if sec is None:
        return None
    raw_x = sec.raw("x")
    n = len(raw_x["value"]) if isinstance(raw_x, dict) and isinstance(raw_x.get("value"), list) else 0
    if n < 1:
        sec.fail("x", "expected {unit: m, value: [x_1, ...]} with at least one station")
    x = np.asarray(sec.quantity("x", "length", (n,)), dtype=float)
    row_names = list(ROW_NAMES_RIGID) + [f"eta_{i + 1}" for i in range(n_modes)]
    shares = np.zeros((n, len(row_names)))
    rows = sec.section("shares")
    for row in list(rows.data):
        if row not in row_names:
            rows.fail(str(row), f"unknown generalized force (known: {', '.join(row_names)})")
        shares[:, row_names.index(row)] = rows.quantity(row, "dimensionless", (n,))
    rows.finish()
    sec.finish()
    try:
        check_stations(x, shares, len(row_names))
    except ValueError as exc:
        sec.fail("shares", str(exc).removeprefix("gust_stations: "))
    return x, shares
