"""`flexflight record`: subscribe to a server and log its stream to Rerun.

    flexflight record --out run.rrd                 # write a recording file
    flexflight record --spawn                       # stream to a new native viewer
    flexflight record --viewer-url rerun+http://127.0.0.1:9876/proxy   # to a running viewer
    flexflight record --repair killed.rrd -o fixed.rrd

`--connect` is the zenoh endpoint of the server, as for every flexflight
client; the Rerun viewer is addressed with `--spawn` / `--viewer-url`.

Scalars are logged at the full state rate, batched with `send_columns` every
`--flush-ms` (default 25 ms of sim or wall time); the 3D pose and elastic
outline are decimated to 50 Hz, the trajectory to 10 Hz and the mode bar
chart to 10 Hz.

The file is written twice, for two failure models.  `--out` itself is a
write-ahead file without footer: small chunks every flush, so a SIGKILLed
recorder leaves a readable file that lacks at most the last flush period (and
maybe a torn last frame; `--repair` completes it).  Beside it, in an unnamed
file (O_TMPFILE) in the same directory, an archive of the same rows in big
chunks with the SDK's footer; its per-chunk footer metadata is what grows, so
big chunks keep memory flat.  SIGINT/SIGTERM flush both, close the archive
(footer written) and rename it over `--out`: a complete, compacted file.  A
killed recorder leaves nothing else behind (the unnamed file vanishes).
`--no-footer` writes the write-ahead file only.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import gc
import os
import threading
import time
import uuid
from pathlib import Path

import orjson

# Process settings for the SDK, effective only before rerun is first imported, never over the user's own:
# - the write-ahead file has no footer on purpose (replaced at clean shutdown): keep the SDK's warning out;
# - the SDK's allocator (mimalloc) returns freed pages at once: with its default purge delay the two streams'
#   transient buffers kept RSS creeping ~0.5 MB/min (flat with 0; same CPU).
os.environ.setdefault("RUST_LOG", "warn,re_log_encoding::rrd::file_sink=error")
os.environ.setdefault("MIMALLOC_PURGE_DELAY", "0")

from flexflight.clients import record_web, rerun_log  # noqa: E402 - after RUST_LOG
from flexflight.clients.connection import add_connection_arguments  # noqa: E402
from flexflight.server.cliopts import quantity  # noqa: E402

DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
ARCHIVE_BATCHER_TICK_S = 2.0  # bar chart and text rows only (see StateLogger): few, and few pending


# ---------------------------------------------------------------- arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_connection_arguments(parser)  # --connect, --zenoh-config, --prefix, --name, --timeout
    out = parser.add_argument_group("rerun output")
    out.add_argument("-o", "--out", metavar="FILE.rrd", help="write the recording to this file")
    out.add_argument("--spawn", action="store_true", help="spawn a native Rerun viewer and stream to it")
    out.add_argument("--viewer-url", metavar="URL", nargs="?", const=DEFAULT_VIEWER_URL,
                     help=f"stream to a running viewer (default URL {DEFAULT_VIEWER_URL})")
    out.add_argument("--no-footer", action="store_true",
                     help="write only the write-ahead file, no archive with footer (--repair adds one later)")
    out.add_argument("--repair", metavar="KILLED.rrd",
                     help="rewrite a killed recording (no footer) as a complete file at --out, then exit")
    record_web.add_arguments(parser)
    what = parser.add_argument_group("what to record")
    what.add_argument("--vehicle", metavar="NAME|FILE", help="shipped vehicle or vehicle YAML for the 3D outline (default: from the server)")
    what.add_argument("--exaggerate", type=float, default=5.0,
                      help="elastic deformation drawn x this factor (default %(default)s)")
    what.add_argument("--flush-ms", type=float, default=25.0,
                      help="write-ahead flush period, bounds what a SIGKILL loses (default %(default)s ms)")
    what.add_argument("--archive-s", type=float, default=30.0,
                      help="archive chunks hold at most this many wall seconds of rows (and 8192 rows, 4 MiB) "
                           "(default %(default)s s)")
    what.add_argument("--duration", type=quantity("time", "s"), metavar="VALUE[s]", help="stop after this much wall time")
    what.add_argument("--until-t", type=quantity("time", "s"), metavar="VALUE[s]", help="stop once sim time reaches this")
    what.add_argument("--max-queue", type=int, default=20000,
                      help="bounded receive queue, states (default %(default)s; when full the oldest are dropped, "
                           "seen as seq gaps)")
    what.add_argument("-q", "--quiet", action="store_true", help="print only the final summary")


# ---------------------------------------------------------------- zenoh side


class _Inbox:
    """Diag and event messages, handed over from zenoh callback threads to the logging thread (rare)."""

    def __init__(self):
        self.items: collections.deque = collections.deque()
        self.ready = threading.Event()

    def put(self, kind: str, msg: dict) -> None:
        self.items.append((kind, msg))
        self.ready.set()


class _StateQueue:
    """States wait in zenoh's own bounded ring (oldest dropped when full) and are decoded by the logging thread.

    No Python callback per state: a callback needs the GIL from a zenoh thread
    1000 times a second, and while the logging thread was busy (a flush) each
    one waited up to the interpreter's switch interval -- the receive path fell
    100 ms and more behind on a loaded machine.  Drops show as seq gaps.
    """

    POLL_S = 0.005  # the logging thread drains this often

    def __init__(self, session, key: str, capacity: int):
        import zenoh

        self._sub = session.declare_subscriber(key, zenoh.handlers.RingChannel(max(int(capacity), 1)))
        self.undecodable = 0

    def drain(self, limit: int = 5000):
        """Decoded state dicts waiting now (at most `limit`, so signals and flushes are not held off)."""
        for _ in range(limit):
            sample = self._sub.try_recv()
            if sample is None:
                return
            try:
                msg = orjson.loads(sample.payload.to_bytes())
            except orjson.JSONDecodeError:
                self.undecodable += 1
                continue
            if isinstance(msg, dict):
                yield msg
            else:
                self.undecodable += 1

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._sub.undeclare()


def _outline(args, info: dict | None):
    """The outline to draw: --vehicle FILE, else the info reply's geometry or vehicle file."""
    from flexflight.server.vehicle import load_vehicle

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
    if not vfile and isinstance(vehicle, str):  # the server names its vehicle: a shipped one?
        vfile = vehicle
    if vfile:
        from flexflight.server.vehicle.shipped import vehicle_path

        try:
            vfile = vehicle_path(vfile)
        except FileNotFoundError:
            return None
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


class _ArchiveFile:
    """Where the complete file is built: an unnamed file in --out's directory, named --out at clean shutdown.

    O_TMPFILE + linkat(/proc/self/fd/N): a SIGKILL leaves no stray file.  Where
    that is unsupported, a hidden `.NAME.PID.part` beside --out (left behind
    by a kill).
    """

    def __init__(self, out):
        self.out = Path(out).resolve()
        self._part = self.out.parent / f".{self.out.name}.{os.getpid()}.part"
        self.fd: int | None = None
        self.path = str(self._part)
        try:
            fd = os.open(self.out.parent, os.O_TMPFILE | os.O_WRONLY, 0o644)
        except (AttributeError, OSError):  # not Linux, or the filesystem cannot
            return
        if os.path.exists(f"/proc/self/fd/{fd}"):
            self.fd, self.path = fd, f"/proc/self/fd/{fd}"
        else:
            os.close(fd)

    def _link(self) -> bool:
        """Give the unnamed file its name: linkat(/proc/self/fd/N, AT_SYMLINK_FOLLOW).

        os.link calls linkat (not link, which would not follow the /proc
        link) only when given a dir fd, hence src_dir_fd.
        """
        try:
            proc_fds = os.open("/proc/self/fd", os.O_RDONLY | os.O_DIRECTORY)
            try:
                os.link(str(self.fd), self._part, src_dir_fd=proc_fds, follow_symlinks=True)
            finally:
                os.close(proc_fds)
            return True
        except OSError:
            return False

    def commit(self) -> None:
        """Atomically replace --out (the write-ahead file) with the finished archive."""
        if self.fd is not None:
            if not self._link():  # copy the unnamed file's bytes out instead
                import shutil

                with open(self.path, "rb") as src, open(self._part, "wb") as dst:
                    shutil.copyfileobj(src, dst, 1 << 22)
            os.close(self.fd)
            self.fd = None
        os.replace(self._part, self.out)

    def discard(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        with contextlib.suppress(OSError):
            self._part.unlink()


class _Outputs:
    """The recording streams of one run: `rec` (write-ahead file and/or viewer), `archive` (file with footer)."""

    def __init__(self, args, blueprint):
        import rerun as rr

        recording_id = str(uuid.uuid4())
        self.rec = rr.RecordingStream("flexflight", recording_id=recording_id,
                                      batcher_config=rr.ChunkBatcherConfig(flush_tick=args.flush_ms / 1e3))
        self.archive = None
        self.archive_file: _ArchiveFile | None = None
        self.note = ""
        self.out = args.out
        sinks = []
        if args.out:
            sinks.append(rr.FileSink(args.out, write_footer=False))
        if args.spawn:
            rr.spawn(connect=False, port=9876, hide_welcome_screen=True, recording=self.rec)
            sinks.append(rr.GrpcSink(DEFAULT_VIEWER_URL))
        elif args.viewer_url:
            sinks.append(rr.GrpcSink(args.viewer_url))
        web = record_web.sink(args)
        if web is not None:
            sinks.append(web)
        self.rec.set_sinks(*sinks, default_blueprint=blueprint)
        self.web_url = record_web.start_viewer(args) if web is not None else None
        if args.out and not args.no_footer:
            try:
                self.archive_file = _ArchiveFile(args.out)
                # Only bar chart and text rows use the archive's batcher: a short tick (pending rows are costly).
                self.archive = rr.RecordingStream(
                    "flexflight", recording_id=recording_id,
                    batcher_config=rr.ChunkBatcherConfig(flush_tick=ARCHIVE_BATCHER_TICK_S))
                self.archive.set_sinks(rr.FileSink(self.archive_file.path), default_blueprint=blueprint)
            except Exception as e:  # noqa: BLE001 - the write-ahead file alone still records everything
                self.note = f"; archive unavailable ({type(e).__name__}: {e}), file left without footer"
                self.archive = None
                if self.archive_file is not None:
                    self.archive_file.discard()
                    self.archive_file = None

    def finish(self) -> str:
        """After the logger's close: complete the archive, rename it over the write-ahead file, close all."""
        how = "write-ahead only (no footer; --repair adds one)" if self.out else "viewer only"
        if self.archive is not None:
            try:
                self.archive.disconnect()  # joins the file writer: footer written
                self.archive_file.commit()
                how = "complete (archive with footer)"
            except OSError as e:
                self.archive_file.discard()
                how = f"write-ahead only: archive not written ({e}); --repair adds a footer"
        self.rec.disconnect()
        return how + self.note


def _close_timeout(args) -> float:
    """How long the final flush waits for the sinks: the file's durability matters, a viewer must not stall us."""
    viewer = bool(args.spawn or args.viewer_url or args.serve_web)
    if args.out:
        return 1.0 if viewer else 10.0
    return 0.5


def run(args) -> int:
    from flexflight.clients.runner import UsageError, guard, output_path, run_client

    if args.repair:
        def repair() -> int:
            if not args.out:
                raise UsageError("--repair needs --out FIXED.rrd")
            if not os.path.isfile(args.repair):
                raise UsageError(f"--repair {args.repair}: no such file")
            output_path(args.out, "recording")
            how = rerun_log.repair(args.repair, args.out)
            print(f"repaired {args.repair} -> {args.out} ({how}); footer written")
            return 0

        return guard("record", repair)

    def before() -> None:
        if not (args.out or args.spawn or args.viewer_url or args.serve_web):
            raise UsageError("give --out FILE.rrd, --spawn, --viewer-url or --serve-web")
        if record_web.check(args):
            raise UsageError(record_web.check(args))
        if args.out:
            output_path(args.out, "recording")

    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    return run_client("record", args, lambda client, stop: _record(args, client, client.info(), say, stop),
                      before=before)


def _record(args, client, info, say, stop) -> int:
    keys = client.keys
    outline = _outline(args, info)
    n_modes = _n_modes(info)
    has_shapes = outline is not None and outline.mode_shapes_m is not None
    outputs = _Outputs(args, rerun_log.blueprint(n_modes, args.exaggerate, has_shapes, with_3d=True))
    logger = rerun_log.StateLogger(outputs.rec, outline=outline, exaggeration=args.exaggerate,
                                   flush_period_s=args.flush_ms / 1e3, flush_timeout_s=_close_timeout(args),
                                   archive=outputs.archive, archive_period_s=args.archive_s)
    logger.log_static({k: v for k, v in info.items() if isinstance(v, (str, int, float))})
    inbox = _Inbox()
    # Everything so far (imports, SDK, outline) lives for the whole run: out of the collector's way, so a full
    # collection (~30 ms here) never stalls the write-ahead flushes.
    gc.collect()
    gc.freeze()
    states = _StateQueue(client.session, keys.state, args.max_queue)
    streams = [client.subscribe(key, callback=lambda m, k=kind: inbox.put(k, m))
               for kind, key in (("diag", keys.diag), ("event", keys.event))]
    if outputs.web_url:
        print(f"flexflight record: web viewer {outputs.web_url} (gRPC {record_web.grpc_url(args)}, buffer "
              f"{args.server_memory_limit})", flush=True)
    say(f"recording {keys.base} -> {args.out or ''}{' (viewer)' if args.spawn or args.viewer_url else ''}; "
        f"scalars at full rate, flush every {args.flush_ms:g} ms; 3D pose 50 Hz, trail 10 Hz, bars 10 Hz"
        + (f"; elastic outline x{args.exaggerate:g}" if has_shapes else "; outline drawn rigid (no mode shapes)"
           if outline is not None else "; no outline"))
    start = time.monotonic()
    first_t = None
    try:
        while not stop:
            if args.duration is not None and time.monotonic() - start >= args.duration:
                stop.set("duration")
                break
            inbox.ready.wait(min(states.POLL_S, max(logger.due_in(), 0.0)))
            inbox.ready.clear()
            for msg in states.drain():
                logger.add(msg)
                first_t = logger.last_t if first_t is None else first_t
                if args.until_t is not None and logger.last_t >= args.until_t:
                    stop.set("until-t")
                if stop:
                    break
            while inbox.items:
                kind, msg = inbox.items.popleft()
                if not isinstance(msg, dict):
                    continue
                if kind == "diag":
                    logger.diag(msg)
                else:
                    logger.event_dict(msg)
            logger.poll()
    finally:
        states.close()
        for stream in streams:
            stream.close()
        logger.close()
        how = outputs.finish()
    wall = time.monotonic() - start
    f = logger.figures()
    size = os.path.getsize(args.out) if args.out and os.path.exists(args.out) else 0
    span = f"t {first_t:.3f}..{logger.last_t:.3f} s" if first_t is not None else "no states"
    say(f"stopped ({stop.reason}): {f['written']} states ({span}) in {wall:.1f} s wall "
        f"({f['written'] / max(wall, 1e-9):.0f} states/s), {f['flushes']} flushes "
        f"(mean {f['flush_ms_mean']:.2f} ms, max {f['flush_ms_max']:.1f} ms), "
        f"seq gaps {f['seq_gaps']} ({f['missing_seq']} missing), "
        f"rejected: non-finite {f['rejected_nonfinite']}, malformed {f['rejected_malformed'] + states.undecodable}"
        + (f", sink flush timeouts {f['sink_timeouts']}" if f["sink_timeouts"] else "")
        + (f"; {args.out}: {size / 1e6:.1f} MB, {how}, {f['archive_chunks']} archive chunks" if args.out else ""))
    if args.quiet:
        print(f"recorded {f['written']} states to {args.out}" + (f" ({how})" if args.out else ""))
    return 0
