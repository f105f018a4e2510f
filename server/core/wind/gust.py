"""The discrete 1-cos gust of 14 CFR 25.341(a) (CS 25.341(a) is the same).

25.341(a)(2):  U = (U_ds / 2) (1 - cos(pi s / H))   for 0 <= s <= 2H, else 0
    s  distance penetrated into the gust (ft), H gust gradient (ft),
    30 ft <= H <= 350 ft  (25.341(a)(3): enough values to find the critical one).
25.341(a)(4):  U_ds = U_ref F_g (H / 350)^(1/6)   (design gust velocity, EAS)
25.341(a)(5)(i), at V_C: U_ref = 56.0 ft/s EAS at sea level, linear to
    44.0 ft/s EAS at 15,000 ft, then linear to 26.0 ft/s EAS at 50,000 ft
    (held above; the regulation stops there).  At V_D half of it (a)(5)(ii).
F_g (25.341(a)(6)) is the flight profile alleviation factor, a parameter here
(default 1, the conservative bound).  The simulation needs a true gust
velocity: U_tas = U_eas sqrt(rho_0 / rho) at the altitude.
"""

from __future__ import annotations

import math

import numpy as np

from flexflight.server.core.atmosphere import RHO0, atmosphere
from flexflight.server.core.jit import kernel

FT = 0.3048
H_MIN_M, H_MAX_M = 30.0 * FT, 350.0 * FT
_UREF_ALT_FT = (0.0, 15000.0, 50000.0)
_UREF_FTPS = (56.0, 44.0, 26.0)


def reference_gust_eas(altitude_m: float, at_vd: bool = False) -> float:
    """U_ref (m/s EAS) of 25.341(a)(5) at an altitude."""
    u = float(np.interp(altitude_m / FT, _UREF_ALT_FT, _UREF_FTPS)) * FT
    return 0.5 * u if at_vd else u


def design_amplitude_tas(gradient_m: float, altitude_m: float, fg: float = 1.0, at_vd: bool = False) -> float:
    """U_ds (m/s, true airspeed) of 25.341(a)(4) for a gust gradient H (m)."""
    check_gradient(gradient_m)
    if not (0.0 < fg <= 1.0):
        raise ValueError(f"flight profile alleviation factor F_g must be in (0, 1], got {fg!r}")
    u_eas = reference_gust_eas(altitude_m, at_vd) * fg * (gradient_m / H_MAX_M) ** (1.0 / 6.0)
    rho = atmosphere(altitude_m)[2]
    return u_eas * math.sqrt(RHO0 / rho)


def check_gradient(gradient_m: float) -> None:
    if not (H_MIN_M - 1e-9 <= gradient_m <= H_MAX_M + 1e-9):
        raise ValueError(f"gust gradient must be within 30..350 ft (9.144..106.68 m), got {gradient_m!r} m")


@kernel
def one_minus_cos(s, gradient, amplitude):
    """25.341(a)(2): gust velocity at penetration distance s (same length unit as gradient)."""
    if s < 0.0 or s > 2.0 * gradient:
        return 0.0
    return 0.5 * amplitude * (1.0 - math.cos(math.pi * s / gradient))
