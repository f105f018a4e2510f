"""`flexflight check FILE`: validate a vehicle file, print a summary or the one error."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexflight.server.vehicle.loader import VehicleError, available_variants, load_vehicle


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="vehicle YAML file")
    parser.add_argument("--variant", help="check only this variant (default: every variant the file has)")
    parser.add_argument("--frequency-scale", type=float, metavar="K",
                        help="multiply every in vacuo modal frequency by K (a stiffness knob)")
    parser.add_argument("--trim", action="store_true", help="also trim each variant at its flight condition")


def run(args: argparse.Namespace) -> int:
    try:
        variants = [args.variant] if args.variant else list(available_variants(args.file)) or [None]
        for variant in variants:
            vehicle = load_vehicle(args.file, variant=variant, frequency_scale=args.frequency_scale)
            print(vehicle.summary())
            if args.trim:
                from flexflight.server.analysis.trim import TrimError, trim

                try:
                    t = trim(vehicle)
                except TrimError as exc:
                    print(f"flexflight check: {exc}", file=sys.stderr)
                    return 1
                print(f"  trim: alpha {t.alpha_rad * 57.29578:.3f} deg, "
                      + ", ".join(f"{k} {v:.4f}" for k, v in t.controls.items()))
    except VehicleError as exc:
        print(f"flexflight check: {exc}", file=sys.stderr)
        return 1
    print(f"{args.file}: OK")
    return 0
