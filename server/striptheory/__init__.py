"""Strip-theory vehicle builder (Waszak & Schmidt 1988, Eqs. 42-54, Table 2).

From lifting-surface stations, a mass distribution and mode shapes to a
`flexflight-vehicle/1` file: see docs/striptheory.md.

    from flexflight.server.striptheory import build_vehicle
    result, vehicle = build_vehicle("vehicles/sources/straight_wing_elastic.yaml",
                                    "vehicles/straight_wing_elastic.yaml")
"""

from flexflight.server.striptheory.builder import Build, build, build_vehicle
from flexflight.server.striptheory.source_model import Source
from flexflight.server.striptheory.surfaces import FORMAT, SourceError, load_source

__all__ = ["FORMAT", "Build", "Source", "SourceError", "build", "build_vehicle", "load_source"]
