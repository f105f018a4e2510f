"""`flexflight script FILE.yaml`: fly a scripted maneuver against a server.

    flexflight script examples/maneuvers/elevator_doublet.yaml --out runs/doublet
    flexflight script examples/maneuvers/elevator_sweep.yaml --compare-linear --bode runs/sweep_bode.png

Lockstep maneuvers pause the server and advance it with ctl/step, one
command period at a time (the command is sent first, and the step reply's
cmd_id confirms it was applied); real-time ones send commands on the wall
clock while the server runs.  Inputs are offsets from the trimmed controls,
taken from the server's reset (or, with --no-reset, from the state at the
start).  Every state message of the maneuver is kept: `--out P` writes P.csv
and P.npz (one row per state message, every field flattened) and a summary is
printed.  The server is left as found (running again if it was running), with
the controls back at trim.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from flexflight.clients import maneuvers as M
from flexflight.clients.maneuver_wind import WindSchedule
from flexflight.clients.connection import add_connection_arguments
from flexflight.server.vehicle.shipped import maneuver_path

DEG = 180.0 / math.pi


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("maneuver", metavar="MANEUVER",
                        help="maneuver file, or a shipped example by name (elevator_doublet, elevator_3211, ...)")
    add_connection_arguments(parser)
    parser.add_argument("-o", "--out", metavar="PATH", help="write PATH.csv and PATH.npz (default: runs/<file stem>)")
    parser.add_argument("--clock", choices=M.CLOCKS, help="override the file's clock (lockstep or realtime)")
    parser.add_argument("--no-reset", action="store_true", help="start from the current state, not a reset to trim")
    parser.add_argument("--compare-linear", action="store_true",
                        help="run the same input through the trimmed linear model and report differences")
    parser.add_argument("--bode", metavar="PNG",
                        help="from an elevator sweep: plot estimated vs analytic q_cockpit/elevator response")
    parser.add_argument("--vehicle", metavar="FILE",
                        help="vehicle file for the linear model (default: vehicles/<server's vehicle>.yaml)")
    parser.add_argument("-q", "--quiet", action="store_true", help="print only the summary")


# ---------------------------------------------------------------- flying


class Run:
    """What one maneuver produced: the states, the commands sent, the trim."""

    def __init__(self, maneuver: M.Maneuver, trim: dict[str, float], t0: float):
        self.maneuver = maneuver
        self.trim = trim
        self.t0 = t0
        self.states: list[dict] = []
        self.cmd_tau: list[float] = []
        self.cmd_values: list[dict[str, float]] = []
        self.cmd_unconfirmed = 0
        self.wall_s = 0.0
        self.stopped: str | None = None

    def command_at(self, tau: float) -> dict[str, float]:
        return {k: float(v[0]) for k, v in self.maneuver.commands([tau], self.trim).items()}


def _trim_controls(state: dict) -> dict[str, float]:
    return {k: float(v) for k, v in state["controls"].items()}


def fly(client, maneuver: M.Maneuver, *, clock: str | None = None, reset: bool = True, say=print) -> Run:
    clock = clock or maneuver.clock
    info = client.info()
    dt = float(info["dt_s"]) * int(info.get("publish_every", 1))
    states = client.subscribe_state()
    # Stepping counts as running: a server in fallback (lost pilot, --cmd-timeout) steps too, and is resumed after.
    was_running = states.wait_latest(client.timeout_s)["status"] in ("running", "fallback")
    if clock == "lockstep":
        client.pause()
    start_state = client.reset()["state"] if reset else states.wait_latest(client.timeout_s)
    if start_state.get("status") == "diverged":
        raise RuntimeError("server is diverged: reset it (or drop --no-reset)")
    states.drain()
    run = Run(maneuver, _trim_controls(start_state), float(start_state["t"]))
    run.states.append(start_state)
    say(f"{maneuver.name}: {maneuver.duration_s:g} s, {clock}, commands at {maneuver.command_rate_hz:g} Hz, "
        f"trim elevator {run.trim.get('elevator_rad', 0) * DEG:.3f} deg, throttle {run.trim.get('throttle', 0):.4f}")
    wall0 = time.monotonic()
    run.wind = WindSchedule(maneuver.wind)
    try:
        if clock == "lockstep":
            _fly_lockstep(client, run, dt, states)
        else:
            _fly_realtime(client, run, states)
    except KeyboardInterrupt:  # Ctrl-C / SIGTERM: keep what was flown
        run.stopped = "interrupted"
    finally:
        client.send_command(**run.trim)  # controls back to trim whatever happened
        run.wind.finish(client)
        run.wall_s = time.monotonic() - wall0
        _collect(run, states, run.states[-1]["seq"] if clock == "lockstep" else None)
        if clock == "lockstep" and was_running:
            client.resume()
    return run


def _wait_stream(states, seq: int, timeout_s: float = 0.5) -> None:
    """Backpressure: let the state stream catch up with a step reply (the server drops, never queues)."""
    deadline = time.monotonic() + timeout_s
    while (states.latest is None or states.latest["seq"] < seq) and time.monotonic() < deadline:
        time.sleep(0.0002)


def _fly_lockstep(client, run: Run, dt: float, states) -> None:
    m = run.maneuver
    per_cmd = max(1, round(1.0 / (m.command_rate_hz * dt)))
    n_cmds = math.ceil(m.duration_s / (per_cmd * dt) - 1e-9)
    for i in range(n_cmds):
        tau = i * per_cmd * dt
        run.wind.due(client, tau)
        cmd = run.command_at(tau)
        cmd_id = client.send_command(**cmd)
        run.cmd_tau.append(tau)
        run.cmd_values.append(cmd)
        reply = client.control("step", {"n": per_cmd})
        state = reply["state"]
        if state.get("cmd_id") != cmd_id:
            run.cmd_unconfirmed += 1
        run.states.append(state)  # the stream has it too; _collect dedups by seq
        _wait_stream(states, state["seq"])
        if state.get("status") == "diverged":
            run.stopped = f"diverged at t={state['t']:.3f} s"
            return


def _fly_realtime(client, run: Run, states) -> None:
    m = run.maneuver
    period = 1.0 / m.command_rate_hz
    next_wall = time.monotonic()
    while True:
        latest = states.latest
        tau = float(latest["t"]) - run.t0
        if tau >= m.duration_s:
            return
        if latest.get("status") == "diverged":
            run.stopped = f"diverged at t={latest['t']:.3f} s"
            return
        run.wind.due(client, tau)
        cmd = run.command_at(tau + period / 2)  # centre of the hold interval
        client.send_command(**cmd)
        run.cmd_tau.append(tau)
        run.cmd_values.append(cmd)
        next_wall += period
        delay = next_wall - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            next_wall = time.monotonic()  # late: do not burst to catch up


def _collect(run: Run, states, last_seq: int | None) -> None:
    """Every streamed state of the maneuver window, in seq order, without duplicates.

    Lockstep: wait (bounded) until the stream has caught up with the last step reply.
    """
    t_end = run.t0 + run.maneuver.duration_s + 1e-9
    got = {s["seq"]: s for s in run.states}
    stream_max = -1
    deadline = time.monotonic() + (2.0 if last_seq is not None else 0.2)
    while time.monotonic() < deadline and (last_seq is None or stream_max < last_seq):
        for s in states.drain():
            stream_max = max(stream_max, s["seq"])
            if run.t0 <= s["t"] <= t_end:
                got.setdefault(s["seq"], s)
        time.sleep(0.01)
    run.states = [got[k] for k in sorted(got) if got[k]["t"] <= t_end]


# ---------------------------------------------------------------- output


def flatten(state: dict, prefix: str = "") -> dict[str, object]:
    """One state message as flat columns: 'pos_ned_m.0', 'sensors.q_cockpit_radps', ..."""
    out: dict[str, object] = {}
    for k, v in state.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, list):
            for i, x in enumerate(v):
                out[f"{key}.{i}"] = x
        else:
            out[key] = v
    return out


def table(run: Run) -> dict[str, np.ndarray]:
    """Columns of the run: tau, every state field, and the commanded input (zero-order hold)."""
    rows = [flatten(s) for s in run.states]
    names = list(rows[0]) if rows else []
    cols: dict[str, np.ndarray] = {}
    t = np.array([r["t"] for r in rows], float)
    cols["tau"] = t - run.t0
    for name in names:
        vals = [r.get(name) for r in rows]
        if name == "status":
            cols[name] = np.array(vals, dtype=str)
        elif name == "cmd_id":
            cols[name] = np.array([-1 if v is None else v for v in vals], dtype=np.int64)
        else:
            cols[name] = np.array(vals, dtype=float)
    if run.cmd_tau:
        idx = np.searchsorted(np.array(run.cmd_tau), cols["tau"] - 1e-9, side="right") - 1
        for wire in run.cmd_values[0]:
            sent = np.array([c[wire] for c in run.cmd_values])
            trim = run.trim.get(wire, 0.0)
            cols[f"cmd.{wire}"] = np.where(idx >= 0, sent[np.clip(idx, 0, None)], trim)
    return cols


def write_outputs(cols: dict[str, np.ndarray], path: str | Path) -> tuple[Path, Path]:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    csv_path, npz_path = path.with_suffix(".csv"), path.with_suffix(".npz")
    names = list(cols)
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for i in range(len(cols["tau"])):
            w.writerow([_cell(cols[n][i]) for n in names])
    np.savez(npz_path, **cols)
    return csv_path, npz_path


def _cell(v):
    if isinstance(v, (np.floating, float)):
        return repr(float(v))
    return v.item() if isinstance(v, np.generic) else v


SUMMARY = (  # (column, label, scale, unit)
    ("alpha_rad", "alpha", DEG, "deg"),
    ("euler_rad.1", "theta", DEG, "deg"),
    ("omega_body_radps.1", "q", DEG, "deg/s"),
    ("sensors.q_cockpit_radps", "q_cockpit", DEG, "deg/s"),
    ("sensors.nz_g", "nz", 1.0, "g"),
    ("airspeed_mps", "airspeed", 1.0, "m/s"),
    ("altitude_m", "altitude", 1.0, "m"),
    ("controls.elevator_rad", "elevator", DEG, "deg"),
    ("controls.throttle", "throttle", 1.0, ""),
)


def summary(run: Run, cols: dict[str, np.ndarray]) -> str:
    n = len(run.states)
    seq = cols.get("seq", np.array([]))
    missing = int(seq[-1] - seq[0] + 1 - n) if n else 0
    sim = float(cols["tau"][-1]) if n else 0.0
    lines = [f"{run.maneuver.name}: {n} states over {sim:.3f} s sim in {run.wall_s:.2f} s wall "
             f"(x{sim / max(run.wall_s, 1e-9):.1f} real time), {len(run.cmd_tau)} commands"
             f"{f', {run.cmd_unconfirmed} not confirmed by the step reply' if run.cmd_unconfirmed else ''}, "
             f"missing seq {missing}, final status {run.states[-1]['status'] if n else '-'}"
             + (f", STOPPED: {run.stopped}" if run.stopped else "")]
    lines.append(f"  {'output':<10} {'start':>11} {'min':>11} {'max':>11} {'end':>11}  unit")
    for col, label, scale, unit in SUMMARY:
        if col in cols and n:
            v = cols[col] * scale
            lines.append(f"  {label:<10} {v[0]:11.5g} {v.min():11.5g} {v.max():11.5g} {v[-1]:11.5g}  {unit}")
    return "\n".join(lines)


# ---------------------------------------------------------------- linear model and frequency response

# linear-model output name -> (table column, label, display scale, unit)
LINEAR_OUTPUTS = (
    ("alpha_rad", "alpha_rad", "alpha", DEG, "deg"),
    ("euler_rad.theta", "euler_rad.1", "theta", DEG, "deg"),
    ("omega_body_radps.q", "omega_body_radps.1", "q", DEG, "deg/s"),
    ("q_cockpit_radps", "sensors.q_cockpit_radps", "q_cockpit", DEG, "deg/s"),
    ("nz_g", "sensors.nz_g", "nz", 1.0, "g"),
    ("airspeed_mps", "airspeed_mps", "airspeed", 1.0, "m/s"),
    ("altitude_m", "altitude_m", "altitude", 1.0, "m"),
)


def linear_setup(info: dict, vehicle_file: str | None = None):
    """The server's vehicle (its file in vehicles/, or vehicle_file) trimmed at the server's condition."""
    from flexflight.server.analysis.trim import trim
    from flexflight.server.vehicle import VEHICLES_DIR, load_vehicle

    path = vehicle_file or Path(VEHICLES_DIR) / f"{info['vehicle']}.yaml"
    vehicle = load_vehicle(path)
    cond = info.get("trim_condition") or {}
    return vehicle, trim(vehicle, cond.get("altitude_m"), cond.get("mach"))


def _uniform(cols: dict, dt: float):
    """Rows resampled on a uniform tau grid (fills the rare dropped state by interpolation)."""
    tau = cols["tau"]
    grid = np.arange(0.0, tau[-1] + 0.5 * dt, dt)
    return grid, lambda name: np.interp(grid, tau, cols[name])


def simulate_linear(model, cols: dict, dt: float):
    """Deviation outputs of the linear model driven by the applied control deviations (zero-order hold)."""
    from scipy.linalg import expm

    grid, at = _uniform(cols, dt)
    u = np.stack([at(f"controls.{name}") - cols[f"controls.{name}"][0] for name in model.input_names], axis=1)
    nx, nu = model.B.shape
    m = np.zeros((nx + nu, nx + nu))
    m[:nx, :nx], m[:nx, nx:] = model.A, model.B
    e = expm(m * dt)
    ad, bd = e[:nx, :nx], e[:nx, nx:]
    x = np.zeros(nx)
    y = np.empty((len(grid), model.C.shape[0]))
    for k in range(len(grid)):
        y[k] = model.C @ x + model.D @ u[k]
        x = ad @ x + bd @ u[k]
    return grid, y


def compare_linear(info: dict, run: Run, cols: dict, vehicle_file: str | None = None) -> tuple[str, dict]:
    """Per-output differences between the server's nonlinear run and the trimmed linear model."""
    from flexflight.server.analysis.linear import linearize

    vehicle, tr = linear_setup(info, vehicle_file)
    model = linearize(vehicle, tr)
    dt = float(np.median(np.diff(cols["tau"])))
    grid, y = simulate_linear(model, cols, dt)
    _, at = _uniform(cols, dt)
    lines = [f"linear model ({vehicle.name}, trimmed at {tr.altitude_m:.0f} m, Mach {tr.mach:.3f}; input: applied "
             f"control deviations): per-output deviation from trim",
             f"  {'output':<10} {'peak |nonlin|':>14} {'max |diff|':>11} {'rms diff':>10} {'max/peak':>9}  unit"]
    figures = {}
    outputs = list(LINEAR_OUTPUTS) + [(f"eta.{i + 1}", f"eta.{i}", f"eta_{i + 1}", 1.0, "1")
                                      for i in range(vehicle.n_modes)]
    for out_name, col, label, scale, unit in outputs:
        if out_name not in model.output_names or col not in cols:
            continue
        nonlin = (at(col) - cols[col][0]) * scale
        lin = y[:, model.output_names.index(out_name)] * scale
        diff = nonlin - lin
        peak = float(np.max(np.abs(nonlin)))
        figures[label] = {"peak": peak, "max_diff": float(np.max(np.abs(diff))),
                          "rms_diff": float(np.sqrt(np.mean(diff**2)))}
        rel = figures[label]["max_diff"] / peak if peak > 0 else 0.0
        lines.append(f"  {label:<10} {peak:14.5g} {figures[label]['max_diff']:11.4g} "
                     f"{figures[label]['rms_diff']:10.4g} {100 * rel:8.2f}%  {unit}")
    return "\n".join(lines), figures


def estimate_frequency_response(cols: dict, segment: M.Segment, dt: float, n_bins: int = 30):
    """q_cockpit/elevator [(rad/s)/deg] from a sweep: cross-spectrum over log-spaced bins (ETFE, averaged).

    A hold after the sweep lets the response decay inside the window (better estimate).
    """
    _, at = _uniform(cols, dt)
    grid = np.arange(0.0, cols["tau"][-1] + 0.5 * dt, dt)
    sel = grid >= segment.start_s  # from rest at the sweep start to the end of the run: the tail's response counts
    u = (at("controls.elevator_rad") - cols["controls.elevator_rad"][0])[sel] * DEG
    y = (at("sensors.q_cockpit_radps") - cols["sensors.q_cockpit_radps"][0])[sel]
    u, y = u - u.mean(), y - y.mean()
    U, Y = np.fft.rfft(u), np.fft.rfft(y)
    f = np.fft.rfftfreq(len(u), dt)
    edges = np.geomspace(segment.f0_hz * 1.1, segment.f1_hz * 0.9, n_bins + 1)
    fc, H = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        k = (f >= lo) & (f < hi)
        if not k.any():
            continue
        fc.append(np.sqrt(lo * hi))
        H.append(np.sum(Y[k] * np.conj(U[k])) / np.sum(np.abs(U[k]) ** 2))
    return np.array(fc), np.array(H)


def analytic_response(model, f_hz: np.ndarray) -> np.ndarray:
    """C (jw I - A)^-1 B + D of a SISO model at f_hz."""
    eye = np.eye(model.A.shape[0])
    return np.array([(model.C @ np.linalg.solve(2j * np.pi * f * eye - model.A, model.B) + model.D)[0, 0]
                     for f in f_hz])


def bode_plot(info: dict, run: Run, cols: dict, png: str | Path, vehicle_file: str | None = None) -> tuple[str, dict]:
    """Estimated vs analytic q_cockpit/elevator from the maneuver's sweep, saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexflight.server.analysis.linear import q_cockpit_per_deg_elevator

    sweeps = [s for s in run.maneuver.sweeps() if s.channel == "elevator"]
    if not sweeps:
        return "no elevator sweep in this maneuver: no frequency response", {}
    seg = sweeps[0]
    vehicle, tr = linear_setup(info, vehicle_file)
    dt = float(np.median(np.diff(cols["tau"])))
    f, H = estimate_frequency_response(cols, seg, dt)
    model = q_cockpit_per_deg_elevator(vehicle, tr)
    fa = np.geomspace(seg.f0_hz, seg.f1_hz, 400)
    Ha, Hb = analytic_response(model, fa), analytic_response(model, f)
    mag_err = 20 * np.log10(np.abs(H) / np.abs(Hb))
    ph_err = np.degrees(np.angle(H / Hb))
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5))
    w, wa = 2 * np.pi * f, 2 * np.pi * fa
    ax1.semilogx(wa, 20 * np.log10(np.abs(Ha)), "-", label="linear model (analytic)")
    ax1.semilogx(w, 20 * np.log10(np.abs(H)), "o", ms=4, label="estimated from the sweep (server)")
    ax1.set_ylabel("|q_cockpit / δe|  [dB of (rad/s)/deg]")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax1.set_title(f"{vehicle.name}: q_cockpit/elevator, {seg.spacing} sweep {seg.f0_hz:g}-{seg.f1_hz:g} Hz, "
                  f"{abs(seg.amplitude) * DEG:g} deg")
    ax2.semilogx(wa, np.degrees(np.unwrap(np.angle(Ha))), "-")
    ph = np.degrees(np.angle(H))
    ref = np.interp(f, fa, np.degrees(np.unwrap(np.angle(Ha))))
    ax2.semilogx(w, ph + 360 * np.round((ref - ph) / 360), "o", ms=4)  # same branch as the analytic curve
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [rad/s]")
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    figures = {"bins": len(f), "mag_err_db_median": float(np.median(np.abs(mag_err))),
               "mag_err_db_max": float(np.max(np.abs(mag_err))), "phase_err_deg_median": float(np.median(np.abs(ph_err)))}
    return (f"frequency response q_cockpit/elevator: {len(f)} bins {f[0]:.3g}-{f[-1]:.3g} Hz; vs analytic: "
            f"|magnitude| error median {figures['mag_err_db_median']:.2f} dB (max {figures['mag_err_db_max']:.2f} dB), "
            f"phase error median {figures['phase_err_deg_median']:.1f} deg; plot {png}"), figures


def run(args) -> int:
    from flexflight.clients.client import ClientError
    from flexflight.clients.connection import client_from_args

    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    try:
        maneuver = M.load(maneuver_path(args.maneuver))
    except FileNotFoundError as e:
        print(f"flexflight script: {e}", file=sys.stderr)
        return 2
    except M.ManeuverError as e:
        print(f"flexflight script: {e}", file=sys.stderr)
        return 2
    try:
        client = client_from_args(args)
    except ClientError as e:
        print(f"flexflight script: {e}", file=sys.stderr)
        return 1
    stop = {"sig": None}
    import signal

    def on_signal(signum, frame):  # Ctrl-C/SIGTERM: stop flying, still write what was flown
        stop["sig"] = signal.Signals(signum).name
        raise KeyboardInterrupt

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            result = fly(client, maneuver, clock=args.clock, reset=not args.no_reset, say=say)
        except KeyboardInterrupt:
            print(f"flexflight script: interrupted ({stop['sig'] or 'SIGINT'}) before flying", file=sys.stderr)
            return 130
        except ClientError as e:
            print(f"flexflight script: {e}", file=sys.stderr)
            return 1
        finally:
            for s, h in old.items():
                signal.signal(s, h)
        cols = table(result)
        out = args.out or str(Path("runs") / Path(args.maneuver).stem)
        csv_path, npz_path = write_outputs(cols, out)
        print(summary(result, cols))
        print(f"wrote {csv_path} and {npz_path} ({len(cols['tau'])} rows, {len(cols)} columns)")
        if args.compare_linear or args.bode:
            info = client.info()
            if args.compare_linear:
                print(compare_linear(info, result, cols, args.vehicle)[0])
            if args.bode:
                print(bode_plot(info, result, cols, args.bode, args.vehicle)[0])
        if result.stopped == "interrupted":
            print(f"flexflight script: interrupted ({stop['sig'] or 'SIGINT'}); wrote what was flown", file=sys.stderr)
            return 130
        return 0 if result.stopped is None else 3
    finally:
        client.close()
