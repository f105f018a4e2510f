"""Shipped data found by name: vehicles (vehicles/*.yaml) and example maneuvers.

The folders sit beside the `server` package both in a checkout (vehicles/,
examples/) and in the wheel (flexflight/vehicles, flexflight/examples), so
they are found by file path, never relative to the working directory.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
VEHICLES_DIR = PACKAGE_ROOT / "vehicles"
MANEUVERS_DIR = PACKAGE_ROOT / "examples" / "maneuvers"
DEFAULT_VEHICLE = "waszak_schmidt_b1"


def _names(directory: Path) -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in directory.glob("*.yaml"))) if directory.is_dir() else ()


def shipped_names() -> tuple[str, ...]:
    return _names(VEHICLES_DIR)


def maneuver_names() -> tuple[str, ...]:
    return _names(MANEUVERS_DIR)


def _resolve(ref, directory: Path, kind: str) -> Path:
    path = Path(ref)
    if path.exists() or path.suffix in (".yaml", ".yml") or len(path.parts) > 1:
        return path  # a path (a missing one is reported by the reader, with its name)
    shipped = directory / f"{path.name}.yaml"
    if shipped.is_file():
        return shipped
    known = ", ".join(_names(directory)) or "none"
    raise FileNotFoundError(f"no {kind} file or shipped {kind} named {str(ref)!r} (shipped: {known})")


def vehicle_path(ref: str | Path | None) -> Path:
    """A shipped vehicle's name ('waszak_schmidt_b1') or a path -> the file's path."""
    return _resolve(DEFAULT_VEHICLE if ref is None else ref, VEHICLES_DIR, "vehicle")


def maneuver_path(ref: str | Path) -> Path:
    """A shipped example maneuver's name ('elevator_doublet') or a path -> the file's path."""
    return _resolve(ref, MANEUVERS_DIR, "maneuver")
