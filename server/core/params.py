"""The numeric parameters the kernels see: plain float64 arrays in a NamedTuple.

Built once from a validated Vehicle (server.vehicle.pack); the core never
sees units, YAML or the Vehicle object.  The index constants below are the
only definition of the layouts.

Generalized forces (Table 3 / Eq. 54 form), one row per generalized force:

    Q_r = qbar S l_r [ C_static[r] . s ]  +  qbar S l_r (lam_r / 2V) [ C_rate[r] . d ]

    s = [1, alpha, beta, delta_1..delta_k, eta_1..eta_N]          (rad, SI)
    d = [alpha_dot, beta_dot, p, q, r, eta_dot_1..eta_dot_N]      (rad/s, 1/s)

with the row's reference length l_r (1 for forces, b for roll and yaw, c for
pitch and the modes) and rate length lam_r (c for X, Z, pitch and the modes,
b for Y, roll and yaw) -- exactly the normalisations of Table 3.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Generalized-force rows.
ROW_X, ROW_Y, ROW_Z, ROW_L, ROW_M, ROW_N = 0, 1, 2, 3, 4, 5
N_RIGID_ROWS = 6
ROW_NAMES_RIGID = ("X", "Y", "Z", "L", "M", "N")

# Static-bracket columns (then one per control surface, then one per mode).
COL_CONST, COL_ALPHA, COL_BETA = 0, 1, 2
COL_SURFACE0 = 3
# Rate-bracket columns (then one per mode).
RCOL_ALPHA_DOT, RCOL_BETA_DOT, RCOL_P, RCOL_Q, RCOL_R = 0, 1, 2, 3, 4
RCOL_ETA_DOT0 = 5

# Scalar parameters.
S_MASS = 0  # kg
S_GRAVITY = 1  # m/s^2
S_AREA = 2  # m^2
S_CHORD = 3  # m
S_SPAN = 4  # m
S_MAX_THRUST = 5  # N at sea level
S_THRUST_DENSITY_EXP = 6  # thrust = throttle * max * (rho/rho0)^exp
S_THRUST_AXIS = 7  # 3 components, unit vector, body axes
S_THRUST_POINT = 10  # 3 components, m, body axes from CG
N_SCALARS = 13


class CoreParams(NamedTuple):
    scalars: np.ndarray  # (N_SCALARS,)
    inertia: np.ndarray  # (3, 3) inertia tensor J, kg m^2
    inertia_inv: np.ndarray  # (3, 3)
    mode_omega: np.ndarray  # (N,) in vacuo frequency, rad/s
    mode_zeta: np.ndarray  # (N,) structural damping ratio
    mode_mass: np.ndarray  # (N,) generalized mass, kg m^2
    coef_static: np.ndarray  # (6+N, 3+k+N)
    coef_rate: np.ndarray  # (6+N, 5+N)
    ref_length: np.ndarray  # (6+N,) l_r
    rate_length: np.ndarray  # (6+N,) lam_r
    pitch_rate_slopes: np.ndarray  # (N,) cockpit q = q + sum s_i eta_dot_i, rad


def row_lengths(n_modes: int, chord: float, span: float) -> tuple[np.ndarray, np.ndarray]:
    """Reference and rate lengths per row, as in Table 3."""
    ref = np.array([1.0, 1.0, 1.0, span, chord, span] + [chord] * n_modes)
    rate = np.array([chord, span, chord, span, chord, span] + [chord] * n_modes)
    return ref, rate
