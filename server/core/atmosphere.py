"""U.S. Standard Atmosphere 1976, 0-86 km (geometric altitude in, SI out).

Seven layers of constant lapse rate in geopotential altitude; below sea level
the first layer is extrapolated (down to -5 km), above 86 km the top is held.
"""

import math

from flexflight.server.core.jit import kernel

G0 = 9.80665  # m/s^2, standard gravity
R_AIR = 287.05287  # J/(kg K), specific gas constant of the 1976 standard
GAMMA = 1.4
EARTH_RADIUS = 6356766.0  # m, the 1976 standard's effective radius
T0 = 288.15  # K
P0 = 101325.0  # Pa
RHO0 = P0 / (R_AIR * T0)  # 1.225 kg/m^3

# Layer base geopotential altitudes (m) and lapse rates (K/m).
_H_BASE = (0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0)
_LAPSE = (-0.0065, 0.0, 0.0010, 0.0028, 0.0, -0.0028, -0.0020, 0.0)


def _layer_bases():
    """Base temperature and pressure of every layer, integrated once."""
    temps, pressures = [T0], [P0]
    for i in range(len(_H_BASE) - 1):
        t, p, lapse = temps[-1], pressures[-1], _LAPSE[i]
        dh = _H_BASE[i + 1] - _H_BASE[i]
        t_next = t + lapse * dh
        if lapse == 0.0:
            p_next = p * math.exp(-G0 * dh / (R_AIR * t))
        else:
            p_next = p * (t_next / t) ** (-G0 / (R_AIR * lapse))
        temps.append(t_next)
        pressures.append(p_next)
    return tuple(temps), tuple(pressures)


_T_BASE, _P_BASE = _layer_bases()


@kernel
def atmosphere(altitude_m):
    """Return (temperature K, pressure Pa, density kg/m^3, speed of sound m/s)."""
    h = min(max(altitude_m, -5000.0), 86000.0)
    geopotential = EARTH_RADIUS * h / (EARTH_RADIUS + h)
    i = 0
    while i < 6 and geopotential >= _H_BASE[i + 1]:
        i += 1
    lapse = _LAPSE[i]
    dh = geopotential - _H_BASE[i]
    t_base = _T_BASE[i]
    temperature = t_base + lapse * dh
    if lapse == 0.0:
        pressure = _P_BASE[i] * math.exp(-G0 * dh / (R_AIR * t_base))
    else:
        pressure = _P_BASE[i] * (temperature / t_base) ** (-G0 / (R_AIR * lapse))
    density = pressure / (R_AIR * temperature)
    sound = math.sqrt(GAMMA * R_AIR * temperature)
    return temperature, pressure, density, sound
