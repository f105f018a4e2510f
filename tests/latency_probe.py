"""Test helper process: command-to-state latency from where it runs (e.g. inside a namespace).

    python -m tests.latency_probe --connect tcp/H:7447 --prefix P --name N [--n 50]

Prints one JSON line: {"n": sent, "ms": [latency of each command whose state arrived]}.
"""

from __future__ import annotations

import argparse
import json

from flexflight.clients.client import Client
from tests.test_router import command_latencies_ms


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--n", type=int, default=50)
    args = ap.parse_args()
    with Client(connect=[args.connect], prefix=args.prefix, name=args.name, timeout_s=30.0) as client:
        ms = command_latencies_ms(client, n=args.n)
    print(json.dumps({"n": args.n, "ms": ms}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
