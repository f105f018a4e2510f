"""`flexflight record`: subscribe to a server and log its stream to Rerun.

    flexflight record --out run.rrd                 # write a recording file
    flexflight record --spawn                       # stream to a new native viewer
    flexflight record --viewer-url rerun+http://127.0.0.1:9876/proxy   # to a running viewer
    flexflight record --repair killed.rrd -o fixed.rrd

`--connect` is the zenoh endpoint of the server, as for every flexflight
client; the Rerun viewer is addressed with `--spawn` / `--viewer-url`.

Scalars are logged at the full state rate, batched with `send_columns` every
`--flush-ms` (default 50 ms of sim or wall time, whichever comes first); the
3D pose and elastic outline are decimated to 50 Hz, the trajectory to 10 Hz
and the mode bar chart to 10 Hz.  SIGINT/SIGTERM flush and close the file
(footer written); a SIGKILLed recorder leaves a readable file that lacks at
most the last flush period and its footer (`--repair` adds one).
"""

from __future__ import annotations

import argparse
import collections
import os
import signal
import sys
import threading
import time
import uuid
from pathlib import Path

from clients import rerun_log
from clients.connection import add_connection_arguments

DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"


# ---------------------------------------------------------------- arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_connection_arguments(parser)  # --connect, --zenoh-config, --prefix, --name, --timeout
    out = parser.add_argument_group("rerun output")
    out.add_argument("--out", "-o", metavar="FILE.rrd", help="write the recording to this file")
    out.add_argument("--spawn", action="store_true", help="spawn a native Rerun viewer and stream to it")
    out.add_argument("--viewer-url", metavar="URL", nargs="?", const=DEFAULT_VIEWER_URL,
                     help=f"stream to a running viewer (default URL {DEFAULT_VIEWER_URL})")
    out.add_argument("--no-footer", action="store_true",
                     help="write no RRD footer (constant memory for very long runs; --repair adds it later)")
    out.add_argument("--repair", metavar="KILLED.rrd",
                     help="rewrite a killed recording (no footer) as a complete file at --out, then exit")
    what = parser.add_argument_group("what to record")
    what.add_argument("--vehicle", metavar="FILE", help="vehicle YAML for the 3D outline (default: from the server)")
    what.add_argument("--exaggerate", type=float, default=5.0,
                      help="elastic deformation drawn x this factor (default %(default)s)")
    what.add_argument("--flush-ms", type=float, default=50.0, help="flush period (default %(default)s ms)")
    what.add_argument("--duration", type=float, help="stop after this many wall seconds")
    what.add_argument("--until-t", type=float, help="stop once sim time reaches this (s)")
    what.add_argument("--max-queue", type=int, default=20000,
                      help="bounded receive queue, states (default %(default)s; overflow is counted and dropped)")
    what.add_argument("--quiet", "-q", action="store_true", help="print only the final summary")


# ---------------------------------------------------------------- zenoh side


class _Inbox:
    """Bounded hand-over from zenoh callback threads to the logging thread."""

    def __init__(self, max_states: int):
        self.items: collections.deque = collections.deque()
        self.max_states = max_states
        self.dropped = 0
        self.ready = threading.Event()

    def put(self, kind: str, msg: dict) -> None:
        if kind == "state" and len(self.items) >= self.max_states:
            self.dropped += 1
            return
        self.items.append((kind, msg))
        self.ready.set()


def _outline(args, info: dict | None):
    """The outline to draw: --vehicle FILE, else the info reply's geometry or vehicle file."""
    from server.vehicle import load_vehicle

    if args.vehicle:
        return rerun_log.Outline.from_geometry(load_vehicle(args.vehicle).geometry)
    info = info or {}
    geo = info.get("geometry")
    if isinstance(geo, dict):
        o = rerun_log.Outline.from_dict(geo)
        if o is not None:
            return o
    vehicle = info.get("vehicle")
    vfile = info.get("vehicle_file") or (vehicle.get("file") if isinstance(vehicle, dict) else None)
    if not vfile and isinstance(vehicle, str):  # the server names its vehicle: look in vehicles/
        from server.vehicle import VEHICLES_DIR

        vfile = Path(VEHICLES_DIR) / f"{vehicle}.yaml"
    if vfile and Path(vfile).is_file():
        try:
            return rerun_log.Outline.from_geometry(load_vehicle(vfile, info.get("variant")).geometry)
        except Exception:  # noqa: BLE001 - drawing is optional; the data is not
            return None
    return None


def _n_modes(info: dict | None) -> int:
    info = info or {}
    for key in ("n_modes", "modes"):
        v = info.get(key)
        if isinstance(v, int):
            return v
        if isinstance(v, list):
            return len(v)
    return 0


# ---------------------------------------------------------------- rerun side


def open_recording(args, blueprint) -> "rerun.RecordingStream":  # noqa: F821
    import rerun as rr

    rec = rr.RecordingStream("flexflight", recording_id=uuid.uuid4())
    sinks = []
    if args.out:
        sinks.append(rr.FileSink(args.out, write_footer=not args.no_footer))
    if args.spawn:
        rr.spawn(connect=False, port=9876, hide_welcome_screen=True, recording=rec)
        sinks.append(rr.GrpcSink(DEFAULT_VIEWER_URL))
    elif args.viewer_url:
        sinks.append(rr.GrpcSink(args.viewer_url))
    rec.set_sinks(*sinks, default_blueprint=blueprint)
    return rec


def _flush_timeout(args) -> float:
    """How long a flush waits for the sinks: the file's durability matters, a viewer must not stall us."""
    viewer = bool(args.spawn or args.viewer_url)
    if args.out:
        return 0.1 if viewer else 1.0
    return 0.0


class _Stop:
    """SIGINT/SIGTERM set a flag; the loop then flushes and closes the file."""

    def __init__(self):
        self.reason: str | None = None
        self._old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handler)

    def _handler(self, signum, frame):
        self.reason = signal.Signals(signum).name

    def restore(self):
        for sig, old in self._old.items():
            signal.signal(sig, old)


def run(args) -> int:
    if args.repair:
        if not args.out:
            print("flexflight record: --repair needs --out FIXED.rrd", file=sys.stderr)
            return 2
        how = rerun_log.repair(args.repair, args.out)
        print(f"repaired {args.repair} -> {args.out} ({how}); footer written")
        return 0
    if not (args.out or args.spawn or args.viewer_url):
        print("flexflight record: give --out FILE.rrd, --spawn or --viewer-url", file=sys.stderr)
        return 2

    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    from clients.client import ClientError
    from clients.connection import client_from_args

    try:
        client = client_from_args(args)
    except ClientError as e:
        print(f"flexflight record: {e}", file=sys.stderr)
        return 1
    try:
        try:
            info = client.info()
        except ClientError as e:
            print(f"flexflight record: {e}", file=sys.stderr)
            return 1
        return _record(args, client, info, say)
    finally:
        client.close()


def _record(args, client, info, say) -> int:
    keys = client.keys
    outline = _outline(args, info)
    n_modes = _n_modes(info)
    has_shapes = outline is not None and outline.mode_shapes_m is not None
    rec = open_recording(args, rerun_log.blueprint(n_modes, args.exaggerate, has_shapes, with_3d=True))
    logger = rerun_log.StateLogger(rec, outline=outline, exaggeration=args.exaggerate,
                                   flush_period_s=args.flush_ms / 1e3,
                                   flush_timeout_s=_flush_timeout(args))
    logger.log_static({k: v for k, v in info.items() if isinstance(v, (str, int, float))})
    inbox = _Inbox(args.max_queue)
    streams = [client.subscribe(key, callback=lambda m, k=kind: inbox.put(k, m))
               for kind, key in (("state", keys.state), ("diag", keys.diag), ("event", keys.event))]
    stop = _Stop()
    say(f"recording {keys.base} -> {args.out or ''}{' (viewer)' if args.spawn or args.viewer_url else ''}; "
        f"scalars at full rate, flush every {args.flush_ms:g} ms; 3D pose 50 Hz, trail 10 Hz, bars 10 Hz"
        + (f"; elastic outline x{args.exaggerate:g}" if has_shapes else "; outline drawn rigid (no mode shapes)"
           if outline is not None else "; no outline"))
    start = time.monotonic()
    first_t = None
    try:
        while stop.reason is None:
            if args.duration is not None and time.monotonic() - start >= args.duration:
                stop.reason = "duration"
                break
            inbox.ready.wait(0.01)
            inbox.ready.clear()
            while inbox.items and stop.reason is None:
                kind, msg = inbox.items.popleft()
                if not isinstance(msg, dict):
                    continue
                if kind == "state":
                    logger.add(msg)
                    first_t = logger.last_t if first_t is None else first_t
                    if args.until_t is not None and logger.last_t >= args.until_t:
                        stop.reason = "until-t"
                elif kind == "diag":
                    logger.diag(msg)
                else:
                    logger.event_dict(msg)
            logger.poll()
    finally:
        for stream in streams:
            stream.close()
        logger.close()
        rec.disconnect()  # writes the footer
        stop.restore()
    wall = time.monotonic() - start
    f = logger.figures()
    size = os.path.getsize(args.out) if args.out and os.path.exists(args.out) else 0
    span = f"t {first_t:.3f}..{logger.last_t:.3f} s" if first_t is not None else "no states"
    say(f"stopped ({stop.reason}): {f['written']} states ({span}) in {wall:.1f} s wall "
        f"({f['written'] / max(wall, 1e-9):.0f} states/s), {f['flushes']} flushes "
        f"(mean {f['flush_ms_mean']:.2f} ms, max {f['flush_ms_max']:.1f} ms), "
        f"seq gaps {f['seq_gaps']} ({f['missing_seq']} missing), queue drops {inbox.dropped}, "
        f"rejected: non-finite {f['rejected_nonfinite']}, malformed {f['rejected_malformed']}"
        + (f", sink flush timeouts {f['sink_timeouts']}" if f["sink_timeouts"] else "") + (f"; {args.out}: {size / 1e6:.1f} MB" if args.out else ""))
    if args.quiet:
        print(f"recorded {f['written']} states to {args.out}")
    return 0
