"""Variants of the shipped B-1 vehicle file for tests: exact text edits, loaded by the real loader.

    path = b1_file(tmp_path, {"body_rate_max: 5 rad/s": "body_rate_max: 0.02 rad/s"})

Every edit must match exactly one place in the file (a changed file fails
loudly instead of silently testing the original).
"""

from __future__ import annotations

from pathlib import Path

from flexflight.server.vehicle import DEFAULT_VEHICLE_PATH


def b1_file(directory: Path, edits: dict[str, str], name: str = "b1_variant.yaml") -> Path:
    text = Path(DEFAULT_VEHICLE_PATH).read_text()
    for old, new in edits.items():
        count = text.count(old)
        if count != 1:
            raise AssertionError(f"{old!r} occurs {count} times in {DEFAULT_VEHICLE_PATH}, expected once")
        text = text.replace(old, new)
    path = Path(directory) / name
    path.write_text(text)
    return path
