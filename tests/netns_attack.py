"""Test helper process: send commands to P/cmd from a bare zenoh session (run inside a namespace).

    python -m tests.netns_attack --connect tcp/H:7447 --key P/cmd --ids-from N --n 50 --how put|publisher
                                 [--mode client|peer] [--user U --password PW]

Prints one JSON line: {"opened": bool, "matched": bool|null, "error": str|null}.  A refused
session is not an error of this tool: it says opened false.
"""

from __future__ import annotations

import argparse
import json
import time

import zenoh

from flexflight.server import protocol as P


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--key", required=True)
    ap.add_argument("--ids-from", type=int, required=True)
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--how", choices=("put", "publisher"), default="put")
    ap.add_argument("--mode", default="client")
    ap.add_argument("--user")
    ap.add_argument("--password")
    args = ap.parse_args()
    config = {"mode": args.mode, "connect": {"endpoints": [args.connect]}, "listen": {"endpoints": []},
              "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}
    if args.user:
        config["transport"] = {"auth": {"usrpwd": {"user": args.user, "password": args.password}}}
    try:
        session = zenoh.open(zenoh.Config.from_json5(json.dumps(config)))
    except zenoh.ZError as e:
        print(json.dumps({"opened": False, "matched": None, "error": str(e)}))
        return 0
    matched = None
    try:
        time.sleep(0.5)  # a peer learns routes, a publisher its match
        ids = range(args.ids_from, args.ids_from + args.n)
        if args.how == "put":
            for cmd_id in ids:
                session.put(args.key, P.command_payload({P.THROTTLE: 0.55}, cmd_id))
                time.sleep(0.005)
        else:
            publisher = session.declare_publisher(args.key)
            deadline = time.monotonic() + 1.0
            while not publisher.matching_status.matching and time.monotonic() < deadline:
                time.sleep(0.02)
            matched = publisher.matching_status.matching
            for cmd_id in ids:
                publisher.put(P.command_payload({P.THROTTLE: 0.55}, cmd_id))
                time.sleep(0.005)
        time.sleep(0.3)
    finally:
        session.close()
    print(json.dumps({"opened": True, "matched": matched, "error": None}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
