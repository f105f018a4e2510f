"""Analytic modes of a uniform Euler-Bernoulli beam and a uniform torsion bar: closed-form references.

* free-free bending  W = cosh bx + cos bx - sig (sinh bx + sin bx),
  sig = (cosh bL - cos bL)/(sinh bL - sin bL), bL = 4.7300, 7.8532, ...
* cantilever bending W = cosh bs - cos bs - sig (sinh bs - sin bs),
  sig = (cosh bL + cos bL)/(sinh bL + sin bL), bL = 1.8751, 4.6941, ...
* free-free torsion cos(n pi x / L); cantilever torsion sin((2n-1) pi s / 2L)

(Blevins, "Formulas for Natural Frequency and Mode Shape", Tables 8-1, 8-2, 12-1.)
"""

import math

import numpy as np

FREE_FREE_BETA_L = (4.730040744862704, 7.853204624095838, 10.995607838001671, 14.137165491257464)
CANTILEVER_BETA_L = (1.8751040687119611, 4.694091132974175, 7.854757438237613, 10.995540734875467)


def free_free_bending(x, length: float, n: int) -> np.ndarray:
    """n-th free-free bending mode on x in [0, L] (W(0) = 2)."""
    bl = FREE_FREE_BETA_L[n - 1]
    b = bl / length
    sig = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    x = np.asarray(x, dtype=float)
    return np.cosh(b * x) + np.cos(b * x) - sig * (np.sinh(b * x) + np.sin(b * x))


def cantilever_bending(s, length: float, n: int) -> np.ndarray:
    """n-th clamped-free bending mode on s in [0, L] (clamped at 0)."""
    bl = CANTILEVER_BETA_L[n - 1]
    b = bl / length
    sig = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
    s = np.asarray(s, dtype=float)
    return np.cosh(b * s) - np.cos(b * s) - sig * (np.sinh(b * s) - np.sin(b * s))


def free_free_torsion(x, length: float, n: int) -> np.ndarray:
    return np.cos(n * math.pi * np.asarray(x, dtype=float) / length)


def cantilever_torsion(s, length: float, n: int) -> np.ndarray:
    return np.sin((2 * n - 1) * math.pi * np.asarray(s, dtype=float) / (2.0 * length))
