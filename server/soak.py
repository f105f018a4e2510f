"""Soak test: the real server at 1 kHz for minutes, with a recorder and a scripted client attached.

    python -m flexflight.server.soak --minutes 10            # the documented long run (docs/reliability.md)
    python -m flexflight.server.soak --seconds 60 --json soak.json

Starts, each in its own process and on a free loopback port: `flexflight
serve` (realtime, --rate), `flexflight record --out` for the whole run,
`flexflight script` cycling through examples/maneuvers/*.yaml in real time
(each one resets the server, flies, writes its CSV/NPZ), and a probe: a
1 kHz sleep loop with 100 us of work per tick (about the loop's duty cycle)
that measures the platform's own stalls at the same time.  This process samples the server's and the
recorder's resident memory once a second (psutil) and keeps every diag message.

Pass criteria (exit status 0 when all hold, 1 otherwise):
- memory flat, server and recorder each: median RSS of the last window
  within 5 % of the first window after warm-up (windows: 10 % of the run, at
  least 10 s; warm-up the same);
- no overrun beyond the platform baseline: every overrun of the server (a
  stall beyond its 100 ms catch-up bound) falls on a moment when the probe
  beside it was stalled too (woke up more than 20 ms late): the machine's
  stall, not the server's;
- sim time locked to wall time: steps x dt + slipped time equals wall time
  over the run within 0.1 s, and |sim - wall| stays under the catch-up bound
  in every diag window without an overrun (an overrun lags by the stall
  itself until the loop re-anchors; those are judged by the overrun count);
- the server never diverged or reported an error, every scripted maneuver
  and the recorder exited 0, the server stopped cleanly.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

SOURCE_ROOT = Path(__file__).resolve().parents[1]
MAX_CATCHUP_S = 0.1  # the server's default catch-up bound
RSS_GROWTH_LIMIT_PCT = 5.0
LOCK_TOLERANCE_S = 0.1
PROBE_STALL_S = 0.02  # a probe wake-up this late marks a platform stall


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _popen(argv: list[str], log_path: Path, **kw) -> subprocess.Popen:
    with open(log_path, "wb") as log:
        return subprocess.Popen(argv, cwd=SOURCE_ROOT, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True, **kw)


def _stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout_s: float = 20.0) -> int:
    if proc.poll() is None:
        try:
            proc.send_signal(sig)
            return proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.wait(timeout_s)


# ---------------------------------------------------------------- tools for the reliability tests
PROBE_WORK_S = 1e-4  # the probe's work per tick: about the server loop's duty cycle at 1 kHz


def stall_probe_child(period_s: float = 1e-3, threshold_s: float = 0.005, work_s: float = 0.0,
                      cpu: int | None = None) -> None:
    """A 1 kHz sleep loop (with work_s of busy work per tick) until SIGTERM; then prints,
    as JSON, every wake-up later than threshold_s as [time.monotonic(), lateness_s]
    (CLOCK_MONOTONIC: comparable across processes).  cpu: run on that CPU only
    (this VM also stalls one virtual CPU at a time: a probe sees its own CPU's)."""
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    late: list[list[float]] = []
    now = time.monotonic
    next_t = now() + period_s
    print("ready", flush=True)
    while not stop:
        d = next_t - now()
        if d > 0:
            time.sleep(d)
        t = now()
        if t - next_t > threshold_s:
            late.append([next_t, t - next_t])
        while now() - t < work_s:
            pass
        next_t = max(next_t + period_s, t)  # no catch-up burst: each stall counts once
    print(json.dumps(late), flush=True)


class StallProbe:
    """The platform's own stalls while a test measures something (a separate process).

        with StallProbe() as probe:
            ...
        probe.stalls(t0, t1, over_s=0.1)   # late wake-ups beyond 100 ms between monotonic t0 and t1
    """

    def __init__(self, work_s: float = 0.0, cpu: int | None = None) -> None:
        self.work_s = work_s
        self.cpu = cpu
        self.late: list[tuple[float, float]] = []
        self._proc: subprocess.Popen | None = None

    def __enter__(self) -> "StallProbe":
        code = f"from flexflight.server.soak import stall_probe_child; stall_probe_child(work_s={self.work_s!r}, cpu={self.cpu!r})"
        self._proc = subprocess.Popen([sys.executable, "-c", code],
                                      cwd=SOURCE_ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                      start_new_session=True)
        self._proc.stdout.readline()
        return self

    def __exit__(self, *exc) -> None:
        proc = self._proc
        try:
            proc.send_signal(signal.SIGTERM)
            out, _ = proc.communicate(timeout=20)
            self.late = [(t, d) for t, d in json.loads(out.strip().splitlines()[-1])]
        except Exception:  # noqa: BLE001 - a probe failure must not hide the test's own result
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    def stalls(self, t0: float, t1: float, over_s: float = 0.1) -> list[float]:
        """Lateness of every wake-up in [t0, t1] beyond over_s."""
        return [d for t, d in self.late if t0 <= t + d and t <= t1 and d > over_s]


class StallProbes:
    """One StallProbe pinned to each CPU this process may use (the VM stalls one CPU at a time too).

        with StallProbes() as probes:
            ...
        probes.stalls(t0, t1, over_s=0.02)   # late wake-ups on any CPU
        probes.stalled_s(t0, t1)             # stall time in [t0, t1] on the worse CPU
    """

    def __init__(self, work_s: float = 0.0) -> None:
        self.probes = [StallProbe(work_s, cpu=cpu) for cpu in sorted(os.sched_getaffinity(0))]

    def __enter__(self) -> "StallProbes":
        for i, probe in enumerate(self.probes):
            try:
                probe.__enter__()
            except BaseException:
                for started in self.probes[:i]:
                    started.__exit__(None, None, None)
                raise
        return self

    def __exit__(self, *exc) -> None:
        for probe in self.probes:
            probe.__exit__(*exc)

    def stalls(self, t0: float, t1: float, over_s: float = 0.1) -> list[float]:
        return sorted(d for probe in self.probes for d in probe.stalls(t0, t1, over_s))

    def stalled_s(self, t0: float, t1: float) -> float:
        """The larger per-CPU sum of late wake-ups (beyond the probe's 5 ms threshold) overlapping [t0, t1]."""
        return max(sum(d for t, d in probe.late if t0 <= t + d and t <= t1) for probe in self.probes)


class DiagLog:
    """Every diag message of a server with its arrival time (time.monotonic)."""

    def __init__(self, client) -> None:
        self.items: list[tuple[float, dict]] = []
        client.subscribe_diag(callback=lambda d: self.items.append((time.monotonic(), d)))

    def wait_count(self, n: int, timeout_s: float = 15.0) -> None:
        deadline = time.monotonic() + timeout_s
        while len(self.items) < n:
            if time.monotonic() > deadline:
                raise TimeoutError(f"only {len(self.items)} diag messages within {timeout_s:g} s")
            time.sleep(0.02)

    def next_after(self, k: int, timeout_s: float = 15.0) -> int:
        """Index of the first message after index k (waits for it)."""
        self.wait_count(k + 2, timeout_s)
        return k + 1

    def rate(self, i: int, j: int) -> float:
        """Steps per wall second of the server between diag messages i and j."""
        (_, a), (_, b) = self.items[i], self.items[j]
        return (b["steps"] - a["steps"]) / (b["uptime_s"] - a["uptime_s"])

    def delta(self, i: int, j: int, field: str):
        return self.items[j][1][field] - self.items[i][1][field]


def run_soak(seconds: float, *, rate_hz: float = 1000.0, workdir: str | None = None, server_args: tuple[str, ...] = (),
             log=print) -> dict:
    """Run the soak for `seconds` (measured part); returns the figures (see `check`)."""
    import psutil

    from flexflight.clients.client import Client

    py = sys.executable
    work = Path(workdir or tempfile.mkdtemp(prefix="flexflight-soak-"))
    work.mkdir(parents=True, exist_ok=True)
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    prefix, name = f"soak-{uuid.uuid4().hex[:8]}", "soak"
    conn = ["--connect", endpoint, "--prefix", prefix, "--name", name]
    cli = [py, "-m", "flexflight.server.cli"]
    server = _popen([*cli, "serve", "--listen", endpoint, "--prefix", prefix, "--name", name, "--rate", str(rate_hz),
                     *server_args], work / "server.log")
    procs: list[subprocess.Popen] = [server]
    diags: list[dict] = []
    events: dict[str, int] = {}
    overrun_events: list[tuple[float, float, int]] = []
    rss: list[tuple[float, int]] = []
    recorder_rss: list[tuple[float, int]] = []
    scripts: list[dict] = []
    stop = threading.Event()
    try:
        client = Client(connect=[endpoint], prefix=prefix, name=name, timeout_s=120.0)
        try:
            client.wait_for_server(120.0)
            client.info(timeout_s=30.0)
            client.subscribe_diag(callback=diags.append)
            clock_offset = time.time() - time.monotonic()

            def on_event(e: dict) -> None:
                events[e["kind"]] = events.get(e["kind"], 0) + 1
                if e["kind"] == "overrun":  # when the stall ended, on the monotonic clock, and how long it was
                    overrun_events.append((e["wall_time"] - clock_offset, e.get("slipped_s", 0.0), e.get("new", 1)))

            client.subscribe_events(callback=on_event)
            recorder = _popen([*cli, "record", *conn, "--out", str(work / "soak.rrd"), "--quiet"], work / "record.log")
            procs.append(recorder)
            probe = StallProbe(work_s=PROBE_WORK_S).__enter__()
            procs.append(probe._proc)
            maneuvers = sorted(glob.glob(str(SOURCE_ROOT / "examples" / "maneuvers" / "*.yaml")))
            t0 = time.monotonic()
            t_end = t0 + seconds
            log(f"soak: {seconds:g} s at {rate_hz:g} Hz, server pid {server.pid}, recorder pid {recorder.pid}, "
                f"{len(maneuvers)} maneuvers in turn, work dir {work}")

            def fly_scripts() -> None:
                i = 0
                while not stop.is_set() and time.monotonic() < t_end - 1.0:
                    m = maneuvers[i % len(maneuvers)]
                    argv = [*cli, "script", m, *conn, "--clock", "realtime", "--quiet", "--out", str(work / f"script_{i}")]
                    started = time.monotonic()
                    proc = _popen(argv, work / f"script_{i}.log")
                    while proc.poll() is None:
                        if stop.is_set() or time.monotonic() > t_end + 5.0:
                            _stop(proc)
                            break
                        time.sleep(0.1)
                    scripts.append({"maneuver": Path(m).stem, "rc": proc.wait(), "wall_s": time.monotonic() - started,
                                    "finished": time.monotonic() <= t_end + 5.0 and not stop.is_set()})
                    i += 1

            flyer = threading.Thread(target=fly_scripts, daemon=True)
            flyer.start()
            proc_info = psutil.Process(server.pid)
            recorder_info = psutil.Process(recorder.pid)
            next_report = t0 + 60.0
            while time.monotonic() < t_end:
                if server.poll() is not None:
                    raise RuntimeError(f"server exited with {server.returncode}")
                rss.append((time.monotonic() - t0, proc_info.memory_info().rss))
                if recorder.poll() is None:
                    recorder_rss.append((time.monotonic() - t0, recorder_info.memory_info().rss))
                if time.monotonic() >= next_report:
                    d = diags[-1] if diags else {}
                    log(f"soak: {time.monotonic() - t0:5.0f} s  rss {rss[-1][1] / 2**20:6.1f} MiB  "
                        f"rate {d.get('achieved_rate_hz', 0):7.1f} Hz  overruns {d.get('overruns')}  "
                        f"late {d.get('late_events')}  scripts {len(scripts)}")
                    next_report += 60.0
                time.sleep(1.0)
            diag_end = list(diags)
            stop.set()
            flyer.join(30.0)
            probe.__exit__(None, None, None)
            t_probe_end = time.monotonic()
            recorder_rc = _stop(recorder)
        finally:
            client.close()
        server_rc = _stop(server, signal.SIGTERM)
    finally:
        stop.set()
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
    probe_late = [d for t, d in probe.late if t0 <= t <= t_end]
    # An overrun is the platform's when the probe beside the server was stalled
    # (> PROBE_STALL_S late) at the same moment: the server's stall spans
    # [end - slipped - catch-up bound, end].
    unexplained = []
    for end, slipped, n in overrun_events:
        if not t0 <= end <= t_end + 1.0:
            continue
        begin = end - slipped - MAX_CATCHUP_S
        if not any(d > PROBE_STALL_S and t < end + 0.05 and t + d > begin - 0.05 for t, d in probe.late):
            unexplained.append({"at_s": round(end - t0, 2), "slipped_s": round(slipped, 3), "overruns": n})
    probe_fig = {
        "probe_s": round(t_probe_end - t0, 1),
        "probe_work_us": PROBE_WORK_S * 1e6,
        "probe_late_over_5ms": len(probe_late),
        "probe_late_over_20ms": sum(1 for d in probe_late if d > PROBE_STALL_S),
        "probe_late_over_100ms": sum(1 for d in probe_late if d > 0.1),
        "probe_late_max_ms": round(max(probe_late, default=0.0) * 1e3, 1),
        "overruns_unexplained": unexplained,
    }
    figures = _figures(seconds, rate_hz, rss, diag_end, events, scripts, probe_fig, recorder_rc, server_rc, work)
    figures["recorder_rss"] = _rss_figures(recorder_rss, seconds)
    figures["server_args"] = list(server_args)
    return figures


def _rss_windows(seconds: float) -> tuple[float, float]:
    """(window, warm-up) of the memory criterion: 10 % of the run, at least 10 s each."""
    window = max(10.0, 0.1 * seconds)
    return window, window


def _rss_figures(rss: list[tuple[float, int]], seconds: float) -> dict:
    """Median RSS of the first window after warm-up and of the last one, and the growth between them."""
    window, warm = _rss_windows(seconds)
    early = [r for t, r in rss if warm <= t < warm + window]
    late = [r for t, r in rss if t >= seconds - window]
    if not early or not late:
        return {"early_mib": None, "late_mib": None, "growth_pct": None}
    a, b = statistics.median(early), statistics.median(late)
    return {"early_mib": round(a / 2**20, 2), "late_mib": round(b / 2**20, 2), "growth_pct": round(100.0 * (b - a) / a, 3)}


def _figures(seconds, rate_hz, rss, diags, events, scripts, probe, recorder_rc, server_rc, work: Path) -> dict:
    window, warm = _rss_windows(seconds)
    server_rss = _rss_figures(rss, seconds)
    first, last = diags[0], diags[-1]
    wall = last["uptime_s"] - first["uptime_s"]
    steps = last["steps"] - first["steps"]
    slipped = last["slipped_s"] - first["slipped_s"]
    windows = diags[1:]
    rrd = work / "soak.rrd"
    return {
        "seconds": seconds,
        "rate_hz": rate_hz,
        "rss_early_mib": server_rss["early_mib"],
        "rss_late_mib": server_rss["late_mib"],
        "rss_max_mib": round(max(r for _, r in rss) / 2**20, 2),
        "rss_growth_pct": server_rss["growth_pct"],
        "rss_windows_s": [warm, warm + window, seconds - window, seconds],
        "wall_s": round(wall, 3),
        "steps": steps,
        "achieved_rate_hz": round(steps / wall, 3),
        "min_window_rate_hz": round(min(d["achieved_rate_hz"] for d in windows), 2),
        "lock_error_s": round(steps / rate_hz + slipped - wall, 4),
        "max_abs_sim_minus_wall_s": round(max(d["max_abs_sim_minus_wall_s"] for d in windows), 4),
        # an overrun window lags by the stall itself before the loop re-anchors: judged by the overrun count
        "max_abs_sim_minus_wall_no_overrun_s": round(max([d["max_abs_sim_minus_wall_s"] for p, d in zip(diags, windows)
                                                          if d["overruns"] == p["overruns"]] or [0.0]), 4),
        "overruns": last["overruns"] - first["overruns"],
        "slipped_s": round(slipped, 4),
        "late_events": last["late_events"] - first["late_events"],
        "work_p99_us_median": statistics.median(d["work_us"]["p99"] for d in windows if d["work_us"]["n"]),
        "work_max_us": max(d["work_us"]["max"] for d in windows),
        "states_published": last["states_published"] - first["states_published"],
        "cmds_accepted": last["cmds_accepted"],
        "cmds_rejected": sum(last["cmds_rejected"].values()),
        "probe": probe,
        "events": events,
        "scripts_run": len(scripts),
        "scripts_failed": [s for s in scripts if s["finished"] and s["rc"] != 0],
        "maneuvers": sorted({s["maneuver"] for s in scripts}),
        "recorder_rc": recorder_rc,
        "recording_mib": round(rrd.stat().st_size / 2**20, 2) if rrd.exists() else 0.0,
        "server_rc": server_rc,
        "work_dir": str(work),
    }


def check(f: dict) -> list[str]:
    """The criteria that failed (empty: the soak passed)."""
    failed = []
    for what, growth in (("resident memory", f["rss_growth_pct"]),
                         ("recorder resident memory", f.get("recorder_rss", {}).get("growth_pct"))):
        if growth is None or not growth < RSS_GROWTH_LIMIT_PCT:
            failed.append(f"{what} grew {growth} % (limit {RSS_GROWTH_LIMIT_PCT:g} %)")
    unexplained = f["probe"]["overruns_unexplained"]
    if unexplained:
        failed.append(f"{sum(u['overruns'] for u in unexplained)} overrun(s) while the platform probe was not "
                      f"stalled: {unexplained}")
    if not abs(f["lock_error_s"]) <= LOCK_TOLERANCE_S:
        failed.append(f"sim time off wall time by {f['lock_error_s']:+.3f} s over the run")
    if not f["max_abs_sim_minus_wall_no_overrun_s"] <= MAX_CATCHUP_S:
        failed.append(f"|sim - wall| reached {f['max_abs_sim_minus_wall_no_overrun_s']:.3f} s in a window without overrun")
    for kind in ("diverged", "error"):
        if f["events"].get(kind):
            failed.append(f"{f['events'][kind]} {kind} event(s)")
    if f["scripts_failed"]:
        failed.append(f"scripted maneuvers failed: {f['scripts_failed']}")
    if f["scripts_run"] < 1:
        failed.append("no scripted maneuver ran")
    if f["recorder_rc"] != 0:
        failed.append(f"recorder exited {f['recorder_rc']}")
    if f["server_rc"] != 0:
        failed.append(f"server exited {f['server_rc']}")
    return failed


def _rss_text(r: dict) -> str:
    if r.get("growth_pct") is None:
        return "not measured"
    return f"{r['early_mib']:.1f} MiB -> {r['late_mib']:.1f} MiB ({r['growth_pct']:+.2f} %)"


def report(f: dict) -> str:
    p = f["probe"]
    return "\n".join([
        f"soak {f['seconds']:g} s at {f['rate_hz']:g} Hz {' '.join(f.get('server_args', []))} with recorder + "
        f"scripted client ({f['scripts_run']} maneuvers)",
        f"  memory: RSS {f['rss_early_mib']:.1f} MiB -> {f['rss_late_mib']:.1f} MiB ({f['rss_growth_pct']:+.2f} %), "
        f"max {f['rss_max_mib']:.1f} MiB; recorder {_rss_text(f.get('recorder_rss') or {})}",
        f"  rate: {f['achieved_rate_hz']:.3f} Hz over {f['wall_s']:.0f} s (lowest 1 s window {f['min_window_rate_hz']:.1f} Hz)",
        f"  lock: steps*dt + slipped - wall = {f['lock_error_s']:+.4f} s; max |sim - wall| "
        f"{f['max_abs_sim_minus_wall_no_overrun_s'] * 1e3:.1f} ms in windows without overrun "
        f"({f['max_abs_sim_minus_wall_s'] * 1e3:.1f} ms in all)",
        f"  overruns {f['overruns']}, {sum(u['overruns'] for u in p['overruns_unexplained'])} of them without a "
        f"platform stall at the same time (probe stalls > 20 ms: {p['probe_late_over_20ms']}, "
        f"> 100 ms: {p['probe_late_over_100ms']}), "
        f"late events {f['late_events']} (probe > 5 ms: {p['probe_late_over_5ms']}), slipped {f['slipped_s']:.3f} s",
        f"  loop work p99 {f['work_p99_us_median']:.0f} us (median of windows), max {f['work_max_us']:.0f} us; "
        f"probe ({p['probe_work_us']:.0f} us of work per 1 ms tick) latest wake-up {p['probe_late_max_ms']:.1f} ms",
        f"  recorder rc {f['recorder_rc']}, {f['recording_mib']:.1f} MiB recorded; server rc {f['server_rc']}; "
        f"events {f['events']}",
    ])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m flexflight.server.soak", description=__doc__.splitlines()[0])
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--minutes", type=float, help="run length in minutes (the documented run: 10)")
    g.add_argument("--seconds", type=float, help="run length in seconds (CI: 60)")
    parser.add_argument("--rate", type=float, default=1000.0, metavar="HZ")
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    parser.add_argument("--workdir", metavar="DIR", help="keep logs, recording and script outputs here")
    parser.add_argument("--rt-priority", type=int, default=0, metavar="N",
                        help="run the server with --rt-priority N (SCHED_FIFO; a loaded machine preempts it less)")
    args = parser.parse_args(argv)
    seconds = args.seconds if args.seconds is not None else 60.0 * (args.minutes if args.minutes is not None else 10.0)
    if not seconds >= 30.0:
        parser.error("the soak needs at least 30 s")
    server_args = ("--rt-priority", str(args.rt_priority)) if args.rt_priority else ()
    figures = run_soak(seconds, rate_hz=args.rate, workdir=args.workdir, server_args=server_args)
    failed = check(figures)
    figures["failed"] = failed
    print(report(figures))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    print("PASS" if not failed else "FAIL: " + "; ".join(failed))
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
