"""`flexflight pilot`: the pilot station (see cli.py for the command, station.py for the loop)."""

from flexflight.clients.pilot.cli import add_arguments, run

__all__ = ["add_arguments", "run"]  # the command's entry points (server/cli.py)
