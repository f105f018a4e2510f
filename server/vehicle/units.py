"""Units of vehicle files: every dimensional value states one, converted to SI once.

A quantity is written either as a string ``"15.3 ft"`` or as a mapping
``{value: [1, 2, 3], unit: ft}`` (for arrays).  Each unit belongs to one
dimension; a key expecting a dimension rejects units of another.
"""

from __future__ import annotations

import math

FT = 0.3048
SLUG = 14.593902937206364
LBF = 4.4482216152605
DEG = math.pi / 180.0

# unit -> (dimension, factor to SI)
UNITS: dict[str, tuple[str, float]] = {
    "m": ("length", 1.0),
    "km": ("length", 1000.0),
    "ft": ("length", FT),
    "in": ("length", 0.0254),
    "nmi": ("length", 1852.0),
    "kg": ("mass", 1.0),
    "slug": ("mass", SLUG),
    "lbm": ("mass", 0.45359237),
    "N": ("force", 1.0),
    "kN": ("force", 1000.0),
    "lbf": ("force", LBF),
    "m^2": ("area", 1.0),
    "ft^2": ("area", FT * FT),
    "kg*m^2": ("inertia", 1.0),
    "slug*ft^2": ("inertia", SLUG * FT * FT),
    "rad": ("angle", 1.0),
    "deg": ("angle", DEG),
    "rad/s": ("angular_rate", 1.0),
    "deg/s": ("angular_rate", DEG),
    "Hz": ("angular_rate", 2.0 * math.pi),  # a frequency in cycles/s, stored as rad/s
    "m/s": ("speed", 1.0),
    "ft/s": ("speed", FT),
    "kt": ("speed", 1852.0 / 3600.0),
    "km/h": ("speed", 1000.0 / 3600.0),
    "1": ("dimensionless", 1.0),
    "1/s": ("per_time", 1.0),
    "1/rad": ("per_angle", 1.0),
    "1/deg": ("per_angle", 1.0 / DEG),
    "s": ("time", 1.0),
}


def units_of(dimension: str) -> list[str]:
    return [u for u, (d, _) in UNITS.items() if d == dimension]


class UnitError(ValueError):
    """A value's unit is missing, unknown or of the wrong dimension."""


def split_quantity(text: str) -> tuple[float, str]:
    """'15.3 ft' -> (15.3, 'ft').  Raises UnitError or ValueError."""
    parts = text.strip().split(None, 1)
    if len(parts) != 2:
        raise UnitError(f"expected 'VALUE UNIT', got {text!r} (the unit is missing)")
    try:
        value = float(parts[0])
    except ValueError:
        raise ValueError(f"{parts[0]!r} is not a number") from None
    return value, parts[1].strip()


def factor(unit: str, dimension: str) -> float:
    """SI factor of `unit`, which must measure `dimension`."""
    if unit not in UNITS:
        raise UnitError(f"unknown unit {unit!r}; for {dimension} use one of: {', '.join(units_of(dimension))}")
    found, scale = UNITS[unit]
    if found != dimension:
        raise UnitError(
            f"unit {unit!r} measures {found}, expected {dimension} (one of: {', '.join(units_of(dimension))})"
        )
    return scale


def si_value(value, dimension: str, missing: str, bare_ok: bool = False) -> float:
    """'VALUE UNIT' text in SI; a plain number only if bare_ok.  UnitError (`missing` when no unit is given)."""
    if bare_ok and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, str):
        raise UnitError(missing)
    magnitude, unit = split_quantity(value)
    return magnitude * factor(unit, dimension)
