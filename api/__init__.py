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

__all__ = ["__version__"]
