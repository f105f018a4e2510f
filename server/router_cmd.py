"""`flexflight router`: a zenoh router where servers and clients on other hosts meet.

    flexflight router --listen tcp/0.0.0.0:7447                      # host R
    flexflight serve  --connect tcp/R:7447                            # host S
    flexflight pilot  --connect tcp/R:7447                            # host P
    flexflight router --secure --zenoh-config secure/router.json5     # authenticated + ACL

This is zenoh's own router (a session in `mode: "router"`), nothing of ours
on the data path: it routes samples, queries and liveliness tokens between
the sessions connected to it, and with `--secure` it is where the access
control is enforced for every session that connects to it.  The flag rules
are the server's: `--listen` (default tcp/127.0.0.1:7447) and `--connect`
(other routers) override a `--zenoh-config` file's endpoints; multicast
scouting is off unless the file turns it on; `--secure` refuses to start
without user/password authentication and an ACL denying by default.

Stops cleanly on Ctrl-C or SIGTERM.  Exit status: 0 after a clean stop, 2 on
bad arguments or a zenoh set-up error.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time

from flexflight.server import protocol as P
from flexflight.server.cliopts import add_quantity, add_zenoh_network, secure_config_ok

ROUTER_MODE = "router"

# The router's lease: each session connected to it gives up on it this long after the last byte (a cut
# link, a hung router) and re-connects, instead of keeping zenoh's 10 s session alive on TCP
# retransmissions that back off to ~1 s apart and so resume late once the link is back.
ROUTER_LEASE_MS = 1000
# Keep-alives per lease.  zenoh closing a session whose link died (the cut pilot's) first flushes what it
# had queued for it, waiting up to one keep-alive interval: with zenoh's 4 per 10 s lease the cut pilot's
# token went 2.5 s after its lease; 20 per 1 s lease bound that at 50 ms (an idle link's keep-alive
# every 50 ms is a few bytes).
ROUTER_KEEP_ALIVE = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_zenoh_network(parser, "another router to connect to, repeatable",
                      "`flexflight gen-secure-config --router ENDPOINT` writes one")
    add_quantity(parser, "--lease", "time", "s", dest="lease_ms", store_unit="ms", default=float(ROUTER_LEASE_MS),
                 help="zenoh lease the router announces: a session whose link to it is cut drops it and "
                      "re-connects after at most this long (default 1 s; zenoh's own is 10 s; a --zenoh-config "
                      "lease wins)")
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S wall seconds (default: run until stopped)")


def router_config(listen=None, connect=None, config_file=None, lease_ms: float | None = ROUTER_LEASE_MS):
    """zenoh's router mode with our defaults (loopback listen, no multicast, the lease and threads above).

    lease_ms: a --zenoh-config file's lease wins; None keeps zenoh's.
    """
    from flexflight.server import zenoh_config as Z

    config = Z.build_config(
        mode=ROUTER_MODE, listen=listen, connect=connect, config_file=config_file, default_listen=[P.DEFAULT_ENDPOINT]
    )
    mode = json.loads(config.get_json("mode"))
    if mode != ROUTER_MODE:
        raise Z.ZenohConfigError(f"{config_file} sets mode {mode!r}; a router needs mode \"router\" (or no mode)")
    Z.fast_reconnect(config)  # to other routers (--connect)
    Z.spare_threads(Z.ROUTER_RUNTIME_THREADS)
    Z.set_lease(config, None if lease_ms is None else round(lease_ms), ROUTER_KEEP_ALIVE)
    return config


def run(args: argparse.Namespace) -> int:
    if args.duration is not None and not args.duration > 0:
        print("flexflight router: --duration must be positive", file=sys.stderr)
        return 2
    import zenoh

    from flexflight.server.zenoh_config import ZenohConfigError

    try:
        config = router_config(args.listen, args.connect, args.zenoh_config, args.lease_ms)
    except ZenohConfigError as e:
        print(f"flexflight router: {e}", file=sys.stderr)
        return 2
    if args.secure and not secure_config_ok("router", config, args.zenoh_config):
        return 2

    stop = threading.Event()
    reason: list[str] = []

    def on_signal(signum, frame):
        reason.append(signal.Signals(signum).name)
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            session = zenoh.open(config)
        except zenoh.ZError as e:
            print(f"flexflight router: cannot open zenoh session: {e}", file=sys.stderr)
            return 2
        try:
            listen = ", ".join(json.loads(config.get_json("listen/endpoints")))
            print(f"flexflight router: ready (zid {session.zid()}, listen {listen})", file=sys.stderr, flush=True)
            deadline = None if args.duration is None else time.monotonic() + args.duration
            while not stop.is_set():
                if deadline is not None and time.monotonic() >= deadline:
                    reason.append(f"--duration {args.duration:g} s elapsed")
                    break
                stop.wait(0.2)
        finally:
            session.close()
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    print(f"flexflight router: stopped ({reason[0] if reason else 'done'})", file=sys.stderr, flush=True)
    return 0
