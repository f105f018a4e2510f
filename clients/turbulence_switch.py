"""One key for the pilot station: step the turbulence off -> light -> moderate -> severe -> off.

The station binds a key to `cycle_turbulence(client)` and shows the line it
returns.  The model (Dryden unless the server already flies von Karman) and
seed are kept; each switch redesigns the filters at the current airspeed.
"""

from __future__ import annotations

from flexflight.server.core.wind.milspec import SEVERITIES

LEVELS = ("off",) + SEVERITIES


def next_level(turbulence: dict) -> str:
    level = "off" if turbulence.get("model", "off") == "off" else turbulence.get("severity", "moderate")
    return LEVELS[(LEVELS.index(level) + 1) % len(LEVELS)]


def cycle_turbulence(client) -> str:
    """Ask the server for the next level; returns a one-line status for the display."""
    current = client.wind()["turbulence"]
    level = next_level(current)
    if level == "off":
        client.wind({"turbulence": {"model": "off"}})
        return "turbulence off"
    model = current["model"] if current.get("model", "off") != "off" else "dryden"
    t = client.wind({"turbulence": {"model": model, "severity": level, "sigma_mps": None}})["turbulence"]
    return f"turbulence {level} ({model}, sigma_w {t['sigma_mps']['w']:.2f} m/s)"
