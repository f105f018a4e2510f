"""The `flexflight` command: one entry point, one subcommand per module.

Each subcommand lives in its own module exposing ``add_arguments(parser)``
and ``run(args) -> int``.  Modules are imported only when their command runs,
so `flexflight check` does not pay for zenoh or rerun start-up.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# command name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("flexflight.server.vehicle.check_cmd", "validate a vehicle file and print a summary"),
    "analyze": ("flexflight.server.analysis.analyze_cmd", "Table 7 comparison: trim, linearize, reduce, poles/zeros"),
    "bench": ("flexflight.server.bench_core", "benchmark the jitted RK4 core (prints figures)"),
    "serve": ("flexflight.server.serve_cmd", "run the real-time simulation server over zenoh"),
    "bench-server": ("flexflight.server.bench_server", "benchmark the running server loop over zenoh (prints figures)"),
    "pilot": ("flexflight.clients.pilot", "pilot station: PFD, joystick/keyboard/pilot model, pitch tasks and scores"),
    "fgfs": ("flexflight.clients.fgfs", "FlightGear out-the-window view: native-fdm packets from the state stream"),
    "script": ("flexflight.clients.script", "fly a scripted maneuver file against a server"),
    "record": ("flexflight.clients.record", "record a server's stream to a Rerun recording"),
    "build-vehicle": ("flexflight.server.striptheory.build_cmd", "build a vehicle file from strip theory and mode shapes"),
    "gen-secure-config": ("flexflight.server.gen_secure_config", "write zenoh configs for serve --secure with fresh credentials"),
}


def _available() -> dict[str, tuple[str, str]]:
    """Commands whose module is importable (lets the CLI grow with the project)."""
    found = {}
    for name, (module, help_text) in COMMANDS.items():
        if importlib.util.find_spec(module.rsplit(".", 1)[0]) is None:
            continue
        try:
            if importlib.util.find_spec(module) is None:
                continue
        except ModuleNotFoundError:
            continue
        found[name] = (module, help_text)
    return found


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = _available()
    parser = argparse.ArgumentParser(prog="flexflight", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_, help_text) in commands.items():
        sub.add_parser(name, help=help_text, add_help=False)
    if not argv or argv[0] not in commands:
        parser.parse_args(argv)  # prints usage / error and exits
        parser.print_help()
        return 2
    name, rest = argv[0], argv[1:]
    module = importlib.import_module(commands[name][0])
    cmd_parser = argparse.ArgumentParser(prog=f"flexflight {name}", description=commands[name][1])
    module.add_arguments(cmd_parser)
    args = cmd_parser.parse_args(rest)
    try:
        return int(module.run(args) or 0)
    except Exception as e:
        # A bad --zenoh-config (or zenoh flag) in any command: one clear line, no traceback.  Looked up, not
        # imported: commands that never touch zenoh do not pay for importing it.
        zenoh_config = sys.modules.get("flexflight.server.zenoh_config")
        if zenoh_config is not None and isinstance(e, zenoh_config.ZenohConfigError):
            print(f"flexflight {name}: {e}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
