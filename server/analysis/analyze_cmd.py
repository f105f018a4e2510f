"""`flexflight analyze`: the Table 7 comparison, as text, JSON and Figs. 6-7."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flexflight.server.analysis.trim import TrimError
from flexflight.server.vehicle import DEFAULT_VEHICLE_PATH, VehicleError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--vehicle", type=Path, default=DEFAULT_VEHICLE_PATH,
                        help="vehicle file with variants C1, C2, C3 (default: the paper's B-1)")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the models as JSON")
    parser.add_argument("--plots", type=Path, metavar="DIR", help="draw Figs. 6 and 7 as PNG files in DIR")
    parser.add_argument("--gust", action="store_true",
                        help="gust response instead: RMS in Dryden/von Karman turbulence, 1-cos peaks (docs/wind.md)")


def run(args: argparse.Namespace) -> int:
    if getattr(args, "gust", False):
        return run_gust(args)
    from flexflight.server.analysis import table7

    try:
        table = table7.compute_table7(args.vehicle)
    except (VehicleError, TrimError) as exc:
        print(f"flexflight analyze: {exc}", file=sys.stderr)
        return 1
    print(table7.report(table))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(table7.to_json(table), indent=2) + "\n")
        print(f"\nwrote {args.json}")
    if args.plots:
        from flexflight.server.analysis.plots import write_figures

        for path in write_figures(table, args.plots):
            print(f"wrote {path}")
    return 0


def run_gust(args: argparse.Namespace) -> int:
    from flexflight.server.analysis import gust

    try:
        results = gust.compute(args.vehicle)
    except (VehicleError, TrimError) as exc:
        print(f"flexflight analyze: {exc}", file=sys.stderr)
        return 1
    print(gust.report(results))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"gust": [r.to_json() for r in results]}, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    if args.plots:
        from flexflight.server.analysis.gust_plots import write_gust_figures

        for path in write_gust_figures(results, args.plots):
            print(f"wrote {path}")
    return 0
