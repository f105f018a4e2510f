"""Load factor at the pilot's station, from the state and its derivative.

Specific force at a point r of the airframe (mean axes, body components),
neglecting the Coriolis term 2 omega x (elastic velocity), which is second
order in the small elastic motion:

    f_r = f_cg + omega_dot x r + omega x (omega x r) + sum_i phi_z,i eta_dd_i e_z
    n_z,cockpit = -f_r,z / g = n_z,cg - [omega_dot x r + omega x (omega x r)]_z / g
                               - sum_i phi_z,i eta_dd_i / g

phi_z,i: the cockpit's z displacement per unit eta_i, from the vehicle file
(sensors.cockpit.mode_displacement_z).  Without it only the rigid terms are
there; without a cockpit position the sensor is the CG's (`elastic_terms`
says which).  Computed from the outputs the core
already produced (x_dot holds omega_dot and eta_dd), so it is exact to the
same model, also under linearization.
"""

from __future__ import annotations

import numpy as np

from flexflight.server.core import state as S


def nz_cockpit_g(x: np.ndarray, xdot: np.ndarray, nz_cg: float, position_m, mode_dz_m, g: float) -> float:
    rx, ry, rz = position_m if position_m is not None else (0.0, 0.0, 0.0)
    p, q, r = x[S.OMEGA].tolist()  # Python floats: numpy scalars cost more than the arithmetic
    pd, qd, rd = xdot[S.OMEGA].tolist()
    # z components of omega_dot x r and omega x (omega x r)
    tangential = pd * ry - qd * rx
    w_dot_r = p * rx + q * ry + r * rz
    centripetal = r * w_dot_r - (p * p + q * q + r * r) * rz
    elastic = 0.0
    if mode_dz_m is not None and len(mode_dz_m):
        n = len(mode_dz_m)
        elastic = float(np.dot(mode_dz_m, xdot[S.ETA0 + n : S.ETA0 + 2 * n]))
    return float(nz_cg - (tangential + centripetal + elastic) / g)


def elastic_terms(vehicle) -> str:
    """How complete the cockpit sensor is for this vehicle (for `info`)."""
    if vehicle.cockpit_position_m is None:
        return "none: the vehicle file gives no sensors.cockpit.position, so it equals nz_g"
    if vehicle.n_modes and vehicle.cockpit_mode_dz_m is None:
        return "rigid-body terms only: the vehicle file gives no sensors.cockpit.mode_displacement_z"
    return "rigid-body and elastic terms"
