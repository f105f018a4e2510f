"""flexflight: real-time flight simulation of elastic airplanes (Waszak & Schmidt 1988).

The installed package maps the repository's folders into one namespace:
``flexflight.server`` (server/), ``flexflight.clients`` (clients/) and the
shipped data ``flexflight.vehicles`` (vehicles/) and ``flexflight.examples``
(examples/).  This module is the public Python API (docs/api.md).
"""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("flexflight")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

from importlib import import_module as _import_module

# Loaded on first use, so `import flexflight` stays cheap for the command line.
_EXPORTS = {"ensemble": "flexflight.server.ensemble", "Member": "flexflight.server.ensemble",
            "EnsembleResult": "flexflight.server.ensemble"}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'flexflight' has no attribute {name!r}")
    value = getattr(_import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value
