"""Synthetic vehicles derived from a real one: for benchmarks and invariant tests.

These are not flight models; they exist to exercise the core at a chosen
size (many modes) or with the aerodynamics switched off.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flexflight.server.vehicle.model import Vehicle, frozen_array


def with_modes(base: Vehicle, n_modes: int, seed: int = 0) -> Vehicle:
    """`base` with n_modes elastic modes: base's rigid aerodynamics, weakly coupled
    modes between 10 and 200 rad/s with small random generalized-force terms."""
    rng = np.random.default_rng(seed)
    n_surf = len(base.surfaces)
    rows, n_static, n_rate = 6 + n_modes, 3 + n_surf + n_modes, 5 + n_modes
    cs = np.zeros((rows, n_static))
    cr = np.zeros((rows, n_rate))
    cs[:6, : 3 + n_surf] = base.coef_static[:6, : 3 + n_surf]
    cr[:6, :5] = base.coef_rate[:6, :5]
    cs[6:, : 3 + n_surf] = 1e-3 * rng.standard_normal((n_modes, 3 + n_surf))
    cs[:, 3 + n_surf :] = 1e-3 * rng.standard_normal((rows, n_modes))
    cr[:, 5:] = -1e-3 * np.abs(rng.standard_normal((rows, n_modes)))
    return dataclasses.replace(
        base,
        name=f"{base.name}_{n_modes}modes",
        mode_names=tuple(f"mode_{i + 1}" for i in range(n_modes)),
        mode_omega_radps=frozen_array(np.linspace(10.0, 200.0, n_modes)),
        mode_zeta=frozen_array(np.full(n_modes, 0.02)),
        mode_mass_kgm2=frozen_array(np.full(n_modes, 1000.0)),
        coef_static=frozen_array(cs),
        coef_rate=frozen_array(cr),
        pitch_rate_slopes_rad=frozen_array(np.full(n_modes, 0.01)),
        geometry=None,
        cockpit_mode_dz_m=None,
        gust_stations=None,
    )


def without_aerodynamics(base: Vehicle) -> Vehicle:
    """`base` with every generalized-force coefficient and the thrust set to zero."""
    return dataclasses.replace(
        base,
        coef_static=frozen_array(np.zeros_like(base.coef_static)),
        coef_rate=frozen_array(np.zeros_like(base.coef_rate)),
        max_thrust_n=0.0,
    )
