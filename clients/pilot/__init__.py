"""`flexflight pilot`: the pilot station (see cli.py for the command, station.py for the loop)."""

from flexflight.clients.pilot.cli import add_arguments, run  # noqa: F401 - the command's entry points
