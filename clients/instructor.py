"""`flexflight instructor`: the instructor station -- take command authority from anyone, reset, trim, pause.

    flexflight instructor                                # type commands: take, reset, trim 3000 0.7, release ...
    flexflight instructor --do "take; trim 3000 0.7; wait 60; release"

The station holds its liveliness token P/commander/<id> while it runs; it
outranks pilot stations and scripts (docs/protocol.md, *Command authority*),
so `take` always succeeds while no other instructor holds authority, and the
others' commands are refused until `release` (or until the station quits: it
gives authority back; killed, its token goes and the server falls back to
trim hold until the next claimant).

Commands (one per line, or `;`-separated with --do):
    take | release | status        command authority
    pause | resume | reset          the simulation (refused while someone else holds authority)
    trim [ALTITUDE_M [MACH]]        re-trim there and reset to it
    wait SECONDS                    keep holding (for --do)
    quit
"""

from __future__ import annotations

import argparse
import os
import re
import socket
import sys
import time

from flexflight.clients.connection import add_connection_arguments

HELP = "commands: take, release, status, pause, resume, reset, trim [ALT_M [MACH]], wait S, quit"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_connection_arguments(parser)
    parser.add_argument("--id", dest="station_id", help="commander id (default instructor-<host>-<pid>)")
    parser.add_argument("--do", metavar="CMDS", help="run these ';'-separated commands, then quit (default: read stdin)")


def default_id() -> str:
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", f"instructor-{socket.gethostname()}-{os.getpid()}")


class Station:
    def __init__(self, client, station_id: str, stop):
        self.client, self.stop = client, stop
        self.supported = "authority" in client.info()
        if self.supported:
            client.become_commander(station_id)
        self.held = False

    def do(self, line: str) -> bool:
        """One command; False to quit.  Errors are printed (the station keeps running)."""
        from flexflight.clients.client import ControlError

        words = line.split()
        if not words:
            return True
        verb, rest = words[0].lower(), words[1:]
        try:
            if verb in ("quit", "exit", "q"):
                return False
            if verb == "wait":
                end = time.monotonic() + float(rest[0] if rest else 1.0)
                while time.monotonic() < end and not self.stop:
                    time.sleep(0.05)
                return not self.stop
            if verb in ("take", "release", "status"):
                if not self.supported:
                    print("this server has no command authority (an older version)", flush=True)
                    return True
                reply = self.client.authority({"status": "query"}.get(verb, verb), role="instructor" if verb == "take" else None)
                self.held = verb == "take" or (self.held and verb != "release")
                print(f"{verb}: {reply.get('message', '')} (holder: {_holder(reply.get('holder'))})", flush=True)
            elif verb in ("pause", "resume", "reset"):
                reply = self.client.control(verb)
                print(f"{verb}: status {reply.get('status')}", flush=True)
            elif verb == "trim":
                alt = float(rest[0]) if rest else None
                mach = float(rest[1]) if len(rest) > 1 else None
                t = self.client.trim(alt, mach)["trim"]
                print(f"trim: {t['altitude_m']:g} m, Mach {t['mach']:g}, alpha {t['alpha_rad'] * 57.2957795:.3f} deg",
                      flush=True)
            else:
                print(f"unknown command {verb!r}; {HELP}", flush=True)
        except ControlError as e:
            print(f"{verb}: refused: {e}", flush=True)
        except (ValueError, IndexError):
            print(f"{verb}: bad arguments; {HELP}", flush=True)
        return True

    def close(self) -> None:
        """Give authority back on the way out (a killed station's token going does the rest)."""
        if self.supported and self.held:
            try:
                self.client.authority("release", timeout_s=2.0)
            except Exception:  # noqa: BLE001 - gone already, or taken by another instructor
                pass


def _holder(h) -> str:
    return "nobody" if not h else f"{h.get('role')} {h.get('src')}"


def run(args) -> int:
    from flexflight.clients.runner import run_client

    def body(client, stop) -> int:
        station = Station(client, args.station_id or default_id(), stop)
        try:
            print(f"flexflight instructor: {client.keys.base} as {client.src or 'anonymous'}; {HELP}", flush=True)
            lines = args.do.split(";") if args.do is not None else None
            if lines is not None:
                for line in lines:
                    if stop or not station.do(line):
                        break
                return 0
            for line in sys.stdin:
                if stop or not station.do(line):
                    break
            return 0
        finally:
            station.close()

    return run_client("instructor", args, body, interrupt=True)
