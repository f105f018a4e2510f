"""Batch simulation: many members at once on all cores (and on Dask), flexibility sweeps."""

from flexflight.server.ensemble.api import ensemble
from flexflight.server.ensemble.members import Member
from flexflight.server.ensemble.result import EnsembleResult

__all__ = ["EnsembleResult", "Member", "ensemble"]
