"""Rerun logging of flexflight state messages, independent of any transport.

`StateLogger` is fed plain protocol-v1 state dicts (plus diag / event dicts)
and writes them to an explicit `rr.RecordingStream` on the ``sim_time``
timeline.  Scalars are buffered per entity and written column-wise with
`send_columns`, so a 1 kHz stream costs a few calls per flush instead of one
`log` per sample.  A flush happens when the buffer spans `flush_period_s` of
sim time (at most once per period of wall time, for fast-clock servers),
when `flush_period_s` of wall time has passed (see `poll`), or when the
buffer is full: buffers are bounded, and a killed process loses at most one
flush period of data (plus the flush in progress, plus whatever time the
platform kept the process off the CPU).

With an `archive` stream the same rows also go, in big chunks, to a second
recording (the file with a footer; see `StateLogger`).

Entity layout (one entity per vector, SI units as published):

    flight/alpha_beta      [alpha, beta] rad
    flight/airspeed        m/s            flight/mach        1
    flight/altitude        m
    attitude/euler         [phi, theta, psi] rad
    rates/body             [p, q, r] rad/s
    position/ned           [north, east, down] m
    velocity/body          [u, v, w] m/s
    wind/ned               [north, east, down] m/s, the air at the CG (steady + turbulence + gust)
    sensors/<name>         every numeric field of ``sensors`` (q_cockpit_radps, nz_g, ...)
    controls/<name>        every numeric field of ``controls`` (elevator_rad, throttle)
    modes/eta, modes/eta_dot   N series each
    modes/deflection       bar chart of eta (decimated, `bar_rate_hz`, 10 Hz)
    world/airplane         Transform3D body -> NED (decimated, `pose_rate_hz`)
    world/airplane/outline static undeformed outline (body axes)
    world/airplane/elastic deformed outline, mode shapes x `exaggeration` (when given)
    world/trajectory       Points3D of the CG path (decimated, `trail_rate_hz`)
    diag/<key>             numeric fields of diag messages
    events                 TextLog: event messages, status changes, recorder notes
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"

# (entity, state field or None, series names); vectors from the rigid state.
_VECTORS: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("flight/alpha_beta", ("alpha_rad", "beta_rad"), ("α [rad]", "β [rad]")),
    ("flight/airspeed", ("airspeed_mps",), ("airspeed [m/s]",)),
    ("flight/mach", ("mach",), ("Mach",)),
    ("flight/altitude", ("altitude_m",), ("altitude [m]",)),
)
_ARRAYS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("attitude/euler", "euler_rad", ("φ [rad]", "θ [rad]", "ψ [rad]")),
    ("rates/body", "omega_body_radps", ("p [rad/s]", "q [rad/s]", "r [rad/s]")),
    ("position/ned", "pos_ned_m", ("north [m]", "east [m]", "down [m]")),
    ("velocity/body", "vel_body_mps", ("u [m/s]", "v [m/s]", "w [m/s]")),
    ("wind/ned", "wind_ned_mps", ("wind north [m/s]", "wind east [m/s]", "wind down [m/s]")),
)
_STILL_AIR = (0.0, 0.0, 0.0)  # servers older than the wind field: still air

# Sensor and control series the protocol names (others get the entity name, default colours).
_NAMED_SERIES = (
    ("sensors/q_cockpit_radps", "q_cockpit [rad/s]"),
    ("sensors/nz_g", "nz [g]"),
    ("controls/elevator_rad", "elevator [rad]"),
    ("controls/throttle", "throttle [0-1]"),
)


@dataclass(frozen=True)
class Outline:
    """What the 3D view draws: body-axes points (m), index pairs, optional mode shapes (N, P, 3) m/unit eta."""

    points_m: np.ndarray
    lines: np.ndarray
    mode_shapes_m: np.ndarray | None = None

    @classmethod
    def from_geometry(cls, geometry) -> Outline | None:
        """From `server.vehicle.Geometry` (or anything with the same attributes)."""
        if geometry is None:
            return None
        shapes = getattr(geometry, "mode_shapes_m", None)
        return cls(np.asarray(geometry.points_m, float), np.asarray(geometry.lines, int).reshape(-1, 2),
                   None if shapes is None else np.asarray(shapes, float))

    @classmethod
    def from_dict(cls, d: dict | None) -> Outline | None:
        """From the JSON form {points_m, lines, mode_shapes_m?} (e.g. an info reply)."""
        if not d or not d.get("points_m"):
            return None
        shapes = d.get("mode_shapes_m")
        return cls(np.asarray(d["points_m"], float), np.asarray(d.get("lines", []), int).reshape(-1, 2),
                   None if shapes is None else np.asarray(shapes, float))

    def deformed(self, eta: np.ndarray, gain: float) -> np.ndarray:
        """Points displaced by gain * sum_i eta_i * shape_i, shape (rows, P, 3) for eta (rows, N)."""
        base = self.points_m[None, :, :]
        if self.mode_shapes_m is None or eta.shape[1] != self.mode_shapes_m.shape[0]:
            return np.repeat(base, eta.shape[0], axis=0)
        return base + gain * np.einsum("rn,npk->rpk", eta, self.mode_shapes_m)

    def segments(self, points: np.ndarray) -> np.ndarray:
        """(rows, P, 3) points -> (rows * L, 2, 3) line segments."""
        return points[:, self.lines, :].reshape(-1, 2, 3)


def euler_to_quat_xyzw(euler: np.ndarray) -> np.ndarray:
    """3-2-1 Euler angles (rows, 3) -> body-to-NED quaternions (rows, 4) as x, y, z, w."""
    h = 0.5 * np.asarray(euler, float)
    cr, sr = np.cos(h[:, 0]), np.sin(h[:, 0])
    cp, sp = np.cos(h[:, 1]), np.sin(h[:, 1])
    cy, sy = np.cos(h[:, 2]), np.sin(h[:, 2])
    return np.stack([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ], axis=1)


def _numeric_items(d: dict | None, prefix: str = ""):
    """Flatten a JSON object to (dotted key, float) for its finite numeric leaves."""
    for k, v in (d or {}).items():
        key = f"{prefix}{k}"
        if isinstance(v, bool):
            yield key, float(v)
        elif isinstance(v, (int, float)):
            if math.isfinite(v):
                yield key, float(v)
        elif isinstance(v, dict):
            yield from _numeric_items(v, key + ".")


class _Column:
    """A bounded, preallocated (capacity, width) float buffer for one entity, with a per-row presence mask."""

    def __init__(self, capacity: int, width: int):
        self.data = np.zeros((capacity, width))
        self.present = np.zeros(capacity, dtype=bool)
        self.width = width


_ELASTIC_RGBA = np.array([255, 140, 0, 255], dtype=np.uint8)


class _SimTimes:
    """sim_time values (s) as an index column of `send_columns` (rerun's `TimeColumnLike` protocol).

    Built once per flush and shared by every entity whose rows are all kept:
    converting the times is a good part of a `send_columns` call.  Rounded
    to the nanosecond (rr.TimeColumn truncates: 0.003 s would be 2999999 ns).
    """

    __slots__ = ("_arr",)

    def __init__(self, t_s: np.ndarray):
        self._arr = pa.array(np.rint(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64), type=pa.duration("ns"))

    def timeline_name(self) -> str:
        return TIMELINE

    def as_arrow_array(self) -> pa.Array:
        return self._arr


class _ArrowColumn:
    """A component column of `send_columns` built directly with pyarrow (rerun's `ComponentColumn` protocol)."""

    __slots__ = ("_descriptor", "_arr")

    def __init__(self, descriptor, arr: pa.Array):
        self._descriptor, self._arr = descriptor, arr

    def component_descriptor(self):
        return self._descriptor

    def as_arrow_array(self) -> pa.Array:
        return self._arr


_POINT3 = pa.list_(pa.field("item", pa.float32(), nullable=False), 3)
_STRIP = pa.list_(pa.field("item", _POINT3, nullable=False))
_ELASTIC_RGBA_U32 = int.from_bytes(_ELASTIC_RGBA.tobytes(), "big")  # 0xRRGGBBAA, rerun's packed colour


def _offsets(rows: int, per_row: int) -> pa.Array:
    return pa.array(np.arange(0, rows * per_row + 1, per_row, dtype=np.int32))


_SCALARS_DESCRIPTOR = rr.Scalars.descriptor_scalars()


def _scalars_column(values: np.ndarray) -> _ArrowColumn:
    """(rows, width) floats as the `Scalars:scalars` column of `send_columns` (list<double> per row).

    What `rr.Scalars.columns(scalars=...)` produces, without its per-call
    conversion machinery (a few times the cost of the send itself);
    tests/test_record_log.py checks the two give the same column.
    """
    # A copy, always: pa.array wraps a float64 buffer without copying, the SDK encodes it later on its own
    # threads, and the logger reuses its row buffers (a view would be overwritten before it is written).
    values = np.array(values, dtype=np.float64, order="C", copy=True)
    rows, width = values.shape
    return _ArrowColumn(_SCALARS_DESCRIPTOR, pa.ListArray.from_arrays(_offsets(rows, width), pa.array(values.reshape(-1))))


def _elastic_columns(segs: np.ndarray) -> list[_ArrowColumn]:
    """(rows, lines, 2, 3) segments as `LineStrips3D` strips + colours, one batch of `lines` strips per row.

    What `rr.LineStrips3D.columns(...).partition(...)` gives, ~50x faster (73 ms
    for 2000 rows of 40 strips, which held off the write-ahead flushes);
    tests/test_record_log.py checks the two give the same columns.
    """
    rows, lines = segs.shape[:2]
    flat = np.array(segs, dtype=np.float32, order="C", copy=True).reshape(-1)  # owned: encoded later, elsewhere
    points = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=_POINT3)
    strips = pa.ListArray.from_arrays(_offsets(rows * lines, 2), points, type=_STRIP)
    colors = pa.array(np.full(rows * lines, _ELASTIC_RGBA_U32, dtype=np.uint32))
    return [_ArrowColumn(rr.LineStrips3D.descriptor_strips(), pa.ListArray.from_arrays(_offsets(rows, lines), strips)),
            _ArrowColumn(rr.LineStrips3D.descriptor_colors(), pa.ListArray.from_arrays(_offsets(rows, lines), colors))]


def _send(rec: rr.RecordingStream, entity: str, kind: str, times: _SimTimes, arrays: tuple) -> None:
    """One `send_columns` of `kind` rows: the same call for the write-ahead and archive streams."""
    if kind == "scalars":
        cols = [_scalars_column(arrays[0])]
    elif kind == "pose":
        cols = rr.Transform3D.columns(translation=arrays[0], quaternion=arrays[1])
    elif kind == "elastic":
        cols = _elastic_columns(arrays[0])
    elif kind == "trail":
        cols = rr.Points3D.columns(positions=arrays[0])
    else:  # pragma: no cover - internal
        raise ValueError(kind)
    rec.send_columns(entity, indexes=[times], columns=cols)


class _Pending:
    """Rows written to the write-ahead stream and waiting to go to the archive as one big chunk."""

    __slots__ = ("kind", "parts", "rows", "nbytes", "since")

    def __init__(self, kind: str, since: float):
        self.kind = kind
        self.parts: list[tuple[np.ndarray, tuple]] = []
        self.rows = 0
        self.nbytes = 0
        self.since = since


class StateLogger:
    """Buffers state dicts and writes them to `rec` on the sim_time timeline.

    archive: an optional second recording stream (same recording id) that
    gets the same rows in big chunks -- per entity, `archive_rows` rows,
    `archive_bytes` bytes or `archive_period_s` of wall time, whichever comes
    first, one entity per flush -- so a sink with a footer there
    keeps only a little metadata per chunk while `rec` (the write-ahead file,
    no footer) gets small chunks every flush.  Only the bar chart and text
    rows go through `rec.log` (the SDK's batcher): give the archive a batcher
    tick of ~2 s, no more -- rows pending in the 0.41 batcher cost kilobytes
    each (a bar chart row ~65 kB).  (Explicit flushes are avoided: even a
    "non-blocking" `flush(timeout_sec=0)` took up to 60 ms on a loaded machine.)
    """

    def __init__(self, rec: rr.RecordingStream, *, outline: Outline | None = None,
                 exaggeration: float = 20.0, flush_period_s: float = 0.025, capacity: int = 2048,
                 pose_rate_hz: float = 50.0, bar_rate_hz: float = 10.0, trail_rate_hz: float = 10.0,
                 flush_timeout_s: float = 1.0, clock=time.monotonic,
                 archive: rr.RecordingStream | None = None, archive_period_s: float = 30.0,
                 archive_rows: int = 8192, archive_bytes: int = 4 << 20, archive_entities_per_flush: int = 1):
        self.rec = rec
        self.archive = archive
        self._recs = (rec,) if archive is None else (rec, archive)
        self.outline = outline
        self.exaggeration = float(exaggeration)
        self.flush_period_s = float(flush_period_s)
        # Faster-than-real-time streams: at most one flush per period of wall time (chunk overhead), full buffers aside.
        self.min_flush_interval_s = self.flush_period_s
        self.capacity = int(capacity)
        self.flush_timeout_s = flush_timeout_s  # the wait for the sinks at close (flushes never wait)
        self.archive_period_s = float(archive_period_s)
        self.archive_rows = int(archive_rows)
        self.archive_bytes = int(archive_bytes)
        self.archive_entities_per_flush = int(archive_entities_per_flush)
        self._clock = clock
        self._decimate = {"pose": 1.0 / pose_rate_hz, "bar": 1.0 / bar_rate_hz, "trail": 1.0 / trail_rate_hz}
        self._next_t = {k: -math.inf for k in self._decimate}
        self._t = np.empty(capacity)
        self._cols: dict[str, _Column] = {}
        self._pending: dict[str, _Pending] = {}
        self._rows = 0
        self._n_modes: int | None = None
        self._last_flush_wall = clock()
        self._last_status: str | None = None
        self._last_authority: dict | None = None
        self._last_seq: int | None = None
        self.last_t: float = 0.0
        # Figures the recorder reports (and benchmarks print).
        self.received = 0
        self.written = 0
        self.rejected_nonfinite = 0
        self.rejected_malformed = 0
        self.sink_timeouts = 0
        self.seq_gaps = 0
        self.missing_seq = 0
        self.flushes = 0
        self.flush_s_total = 0.0
        self.flush_s_max = 0.0
        self.archive_chunks = 0
        self.archive_s_max = 0.0
        self._static_done = False

    def _log(self, entity: str, archetype, static: bool = False) -> None:
        """rec.log to every stream (the archetype is converted once)."""
        for rec in self._recs:
            rec.log(entity, archetype, static=static)

    def _set_time(self, t: float) -> None:
        for rec in self._recs:
            rec.set_time(TIMELINE, duration=t)

    # ---- static part -------------------------------------------------

    def log_static(self, info: dict | None = None) -> None:
        """Series names, the outline and the coordinate system; call once before data."""
        for entity, _, names in _VECTORS:
            self._log(entity, rr.SeriesLines(names=list(names)), static=True)
        for entity, _, names in _ARRAYS:
            self._log(entity, rr.SeriesLines(names=list(names)), static=True)
        for entity, name in _NAMED_SERIES:  # names only: static colours here blanked the bar chart (viewer 0.41)
            self._log(entity, rr.SeriesLines(names=[name]), static=True)
        self._log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)  # NED: z down
        self._log("world/trajectory", rr.Points3D.from_fields(radii=rr.Radius.ui_points(2.5), colors=[80, 170, 255]),
                  static=True)
        if self.outline is not None:
            self._log("world/airplane/outline",
                      rr.LineStrips3D(self.outline.segments(self.outline.points_m[None]), colors=[120, 120, 120],
                                      radii=rr.Radius.ui_points(1.0)), static=True)
        if info:
            text = "\n".join(f"{k}: {v}" for k, v in info.items() if k not in ("geometry",))
            self._log("vehicle/info", rr.TextDocument(text), static=True)
        self._static_done = True
        self._warm_up()

    @staticmethod
    def _warm_up() -> None:
        """Build (not send) one of everything a flush sends: the first bar chart alone imported ~100 ms of
        conversion code, during which a just-started recorder wrote nothing."""
        one = np.zeros((1, 3))
        _SimTimes(np.zeros(1))
        _scalars_column(one)
        rr.Transform3D.columns(translation=one, quaternion=np.array([[0.0, 0.0, 0.0, 1.0]]))
        rr.Points3D.columns(positions=one)
        _elastic_columns(np.zeros((1, 1, 2, 3)))
        rr.BarChart(np.zeros(2), abscissa=np.arange(1.0, 3.0))
        rr.TextLog("warm-up", level="INFO")

    def _log_mode_names(self, n: int) -> None:
        self._mode_numbers = np.arange(1, n + 1, dtype=float)
        self._log("modes/eta", rr.SeriesLines(names=[f"η{i + 1}" for i in range(n)]), static=True)
        self._log("modes/eta_dot", rr.SeriesLines(names=[f"η̇{i + 1} [1/s]" for i in range(n)]), static=True)

    # ---- feeding -----------------------------------------------------

    def add(self, state: dict) -> None:
        """Buffer one state message; flushes when the buffer is due or full."""
        self.received += 1
        seq = state.get("seq")
        if isinstance(seq, int):
            if self._last_seq is not None and seq > self._last_seq + 1:
                self.seq_gaps += 1
                self.missing_seq += seq - self._last_seq - 1
            self._last_seq = seq
        try:
            t = float(state["t"])
        except (KeyError, TypeError, ValueError) as e:
            self._malformed(seq, e)
            return
        status = state.get("status")
        if status != self._last_status:
            self.event(f"status: {status}", "WARN" if status in ("diverged", "fallback") else "INFO", t=t)
            self._last_status = status
        holder = state.get("authority")
        if holder != self._last_authority:  # every change of command authority, at the sim time it took effect
            who = f"{holder.get('role')} {holder.get('src')}" if isinstance(holder, dict) else "nobody"
            self.event(f"authority: {who}", "INFO", t=t)
            self._last_authority = holder
        if self._rows and (self._rows >= self.capacity or (
                t - self._t[0] >= self.flush_period_s
                and self._clock() - self._last_flush_wall >= self.min_flush_interval_s)):
            self.flush()
        i = self._rows
        self._t[i] = t
        try:
            for entity, fields, _ in _VECTORS:
                self._put(entity, i, [state[f] for f in fields])
            for entity, field, _ in _ARRAYS:
                self._put(entity, i, state.get(field, _STILL_AIR) if field == "wind_ned_mps" else state[field])
            for group in ("sensors", "controls"):
                for key, v in (state.get(group) or {}).items():
                    if isinstance(v, (int, float)) and not isinstance(v, bool):
                        self._put(f"{group}/{key}", i, (v,))
            eta = state.get("eta") or []
            if self._n_modes is None:
                self._n_modes = len(eta)
                if eta:
                    self._log_mode_names(len(eta))
            if eta:
                self._put("modes/eta", i, eta)
                self._put("modes/eta_dot", i, state["eta_dot"])
        except (KeyError, TypeError, ValueError) as e:  # malformed message: drop the row, say so once
            for col in self._cols.values():
                col.present[i] = False
            self._malformed(seq, e)
            return
        self._rows += 1
        if math.isfinite(t):
            self.last_t = t

    def _malformed(self, seq, e: Exception) -> None:
        if self.rejected_malformed == 0:
            self.event(f"recorder: malformed state seq={seq} ({type(e).__name__}: {e}); such states are skipped",
                       "WARN")
        self.rejected_malformed += 1

    def _put(self, entity: str, i: int, values) -> None:
        col = self._cols.get(entity)
        if col is None:
            col = self._cols[entity] = _Column(self.capacity, len(values))
        if len(values) != col.width:
            raise ValueError(f"{entity}: expected {col.width} values, got {len(values)}")
        col.data[i] = values
        col.present[i] = True

    def diag(self, d: dict) -> None:
        """Numeric fields of a diag message as scalars at the latest sim time (or its own 't')."""
        t = d.get("t", self.last_t)
        t = float(t) if isinstance(t, (int, float)) and math.isfinite(t) else self.last_t
        tt = np.array([t])
        for key, v in _numeric_items(d):  # columns, like the state scalars: big chunks in the archive
            if key in ("t", "v"):
                continue
            self._emit(f"diag/{key.replace('.', '/')}", "scalars", tt, (np.array([[v]]),))

    def event(self, message: str, level: str = "INFO", t: float | None = None) -> None:
        self._set_time(self.last_t if t is None else t)
        self._log("events", rr.TextLog(message, level=level))

    def event_dict(self, d: dict) -> None:
        msg = d.get("message") or str(d)
        t = d.get("t")
        self.event(str(msg), str(d.get("level", "INFO")).upper(),
                   t=float(t) if isinstance(t, (int, float)) and math.isfinite(t) else None)

    # ---- writing -----------------------------------------------------

    def due_in(self) -> float:
        """Wall seconds until `poll` will flush."""
        return self._last_flush_wall + self.flush_period_s - self._clock()

    def poll(self) -> bool:
        """Flush when `flush_period_s` of wall time has passed since the last flush; True if flushed."""
        if self._clock() - self._last_flush_wall >= self.flush_period_s:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Write the buffered rows as columns; never waits for the sinks (their threads write the bytes).

        Columns bypass the SDK's batcher; the few `log` rows (bar chart, text)
        leave it on its tick: give `rec` a batcher tick of about one flush
        period.  (A "non-blocking" `rec.flush(timeout_sec=0)` here took up
        to 60 ms on a loaded machine.)

        The write-ahead stream gets one small chunk per entity; rows due for
        the archive are handed over a couple of entities per flush.
        """
        start = time.perf_counter()
        n = self._rows
        if n:
            t = self._t[:n].copy()
            keep = np.isfinite(t)  # we never record NaN/Inf: a state with any is dropped whole
            for col in self._cols.values():
                keep &= ~col.present[:n] | np.isfinite(col.data[:n]).all(axis=1)
            bad = int(n - keep.sum())
            if bad:
                if self.rejected_nonfinite == 0:
                    self.event("recorder: states with NaN/Inf values arrived; such states are not recorded", "WARN")
                self.rejected_nonfinite += bad
            self._log_decimated(t, keep)
            times = _SimTimes(t)  # shared by every entity with all rows kept (the usual case)
            for entity, col in self._cols.items():
                rows = keep & col.present[:n]
                if rows.all():
                    self._emit(entity, "scalars", t, (col.data[:n],), times)
                elif rows.any():
                    self._emit(entity, "scalars", t[rows], (col.data[:n][rows],))
                col.present[:n] = False
            self.written += n - bad
            self._rows = 0
        if self.archive is not None:
            self._archive_step()
        dt = time.perf_counter() - start
        self.flushes += 1
        self.flush_s_total += dt
        self.flush_s_max = max(self.flush_s_max, dt)
        self._last_flush_wall = self._clock()

    def _emit(self, entity: str, kind: str, t: np.ndarray, arrays: tuple, times: _SimTimes | None = None) -> None:
        """To the write-ahead stream now; to the archive's pending rows (copied: our buffers are reused)."""
        _send(self.rec, entity, kind, _SimTimes(t) if times is None else times, arrays)
        if self.archive is not None:
            p = self._pending.get(entity)
            if p is None:
                p = self._pending[entity] = _Pending(kind, self._clock())
            part = (np.array(t), tuple(np.array(a) for a in arrays))
            p.parts.append(part)
            p.rows += len(t)
            p.nbytes += part[0].nbytes + sum(a.nbytes for a in part[1])

    def _archive_step(self, force: bool = False) -> None:
        """Send due pending rows to the archive as one chunk per entity (all of them if `force`)."""
        start = time.perf_counter()
        now = self._clock()
        sent = 0
        for entity in list(self._pending):
            p = self._pending[entity]
            if not force and (p.rows < self.archive_rows and p.nbytes < self.archive_bytes
                              and now - p.since < self.archive_period_s):
                continue
            del self._pending[entity]
            t = np.concatenate([part[0] for part in p.parts])
            arrays = tuple(np.concatenate([part[1][k] for part in p.parts]) for k in range(len(p.parts[0][1])))
            _send(self.archive, entity, p.kind, _SimTimes(t), arrays)
            self.archive_chunks += 1
            sent += 1
            if not force and sent >= self.archive_entities_per_flush:
                break
        if sent:
            self.archive_s_max = max(self.archive_s_max, time.perf_counter() - start)

    def _pick(self, kind: str, t: np.ndarray, keep: np.ndarray) -> np.ndarray:
        """Row indices at most one per decimation period of `kind` (sim time)."""
        period = self._decimate[kind]
        rows = []
        nxt = self._next_t[kind]
        for i in np.flatnonzero(keep):
            ti = t[i]
            if ti >= nxt or ti < nxt - 2 * period:  # also restart after time jumps back (reset)
                rows.append(i)
                nxt = ti + period
        self._next_t[kind] = nxt
        return np.asarray(rows, dtype=int)

    def _log_decimated(self, t: np.ndarray, keep: np.ndarray) -> None:
        pos = self._cols["position/ned"].data
        euler = self._cols["attitude/euler"].data
        rows = self._pick("pose", t, keep)
        if rows.size:
            self._emit("world/airplane", "pose", t[rows], (pos[rows], euler_to_quat_xyzw(euler[rows])))
            eta_col = self._cols.get("modes/eta")
            o = self.outline
            if o is not None and o.mode_shapes_m is not None and eta_col is not None and eta_col.present[rows].all():
                pts = o.deformed(eta_col.data[rows], self.exaggeration)
                self._emit("world/airplane/elastic", "elastic", t[rows],
                           (o.segments(pts).reshape(rows.size, len(o.lines), 2, 3),))
        rows = self._pick("trail", t, keep)
        if rows.size:
            self._emit("world/trajectory", "trail", t[rows], (pos[rows],))
        eta_col = self._cols.get("modes/eta")
        if eta_col is not None:
            for i in self._pick("bar", t, keep & eta_col.present[:len(t)]):  # one 1-D tensor per log call
                self._set_time(float(t[i]))
                self._log("modes/deflection", rr.BarChart(eta_col.data[i].copy(), abscissa=self._mode_numbers))

    def close(self) -> None:
        """Flush what is buffered, hand every pending row to the archive, and wait for the sinks."""
        self.flush()
        if self.archive is not None:
            self._archive_step(force=True)
        for rec in self._recs:
            try:
                rec.flush(timeout_sec=self.flush_timeout_s)
            except RuntimeError:  # a slow or absent viewer: counted, never fatal
                self.sink_timeouts += 1

    def figures(self) -> dict:
        return {
            "received": self.received, "written": self.written, "rejected_nonfinite": self.rejected_nonfinite,
            "rejected_malformed": self.rejected_malformed, "sink_timeouts": self.sink_timeouts,
            "seq_gaps": self.seq_gaps, "missing_seq": self.missing_seq, "flushes": self.flushes,
            "flush_ms_mean": 1e3 * self.flush_s_total / max(self.flushes, 1), "flush_ms_max": 1e3 * self.flush_s_max,
            "archive_chunks": self.archive_chunks, "archive_ms_max": 1e3 * self.archive_s_max,
        }


def blueprint(n_modes: int, exaggeration: float, has_shapes: bool, with_3d: bool = True) -> rrb.Blueprint:
    """Default layout: 3D views + mode bars on the left, grouped time series on the right."""
    series = [
        rrb.TimeSeriesView(name="α, β [rad]", origin="flight/alpha_beta"),
        rrb.TimeSeriesView(name="Airspeed [m/s]", origin="flight/airspeed"),
        rrb.TimeSeriesView(name="Altitude [m]", origin="flight/altitude"),
        rrb.TimeSeriesView(name="Euler angles [rad]", origin="attitude/euler"),
        rrb.TimeSeriesView(name="Body rates, cockpit q [rad/s]", origin="/",
                           contents=["rates/body", "sensors/q_cockpit_radps"]),
        rrb.TimeSeriesView(name="Controls", origin="controls"),
    ]
    if n_modes:
        series += [rrb.TimeSeriesView(name="η", origin="modes/eta"),
                   rrb.TimeSeriesView(name="η̇ [1/s]", origin="modes/eta_dot")]
    left = []
    if with_3d:
        shape_note = f"elastic ×{exaggeration:g}" if has_shapes else "rigid outline (no mode shapes)"
        left += [
            rrb.Spatial3DView(name=f"Airplane, body axes ({shape_note})", origin="world/airplane"),
            rrb.Spatial3DView(name="Trajectory (NED)", origin="world",
                              contents=["+ world/**", "- world/airplane/elastic"],
                              time_ranges=rrb.VisibleTimeRange(
                                  TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                  end=rrb.TimeRangeBoundary.cursor_relative())),
        ]
    if n_modes:
        left.append(rrb.BarChartView(name="Modal deflections η (now)", origin="modes/deflection"))
    left.append(rrb.Tabs(
        rrb.TextLogView(name="Events", origin="events"),
        rrb.TimeSeriesView(name="Server loop rate [Hz]", origin="/",
                           contents=["diag/achieved_rate_hz", "diag/rate_hz"]),
        rrb.TimeSeriesView(name="Server step work [us]", origin="diag/work_us"),
    ))
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left), rrb.Grid(*series, grid_columns=2), column_shares=[2, 3]),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE, play_state="following"),
        collapse_panels=True,
    )


# ---- reading back (tests, plots, repair) ---------------------------------


_RRD_HEADER = 12  # "RRF2", version, options
_FRAME_HEADER = 16  # kind: u64 LE, payload length: u64 LE
_FOOTER_TRAILER = 32  # after the footer frame: offset, length, crc, "RRF2FOOT", version


def complete_length(path) -> tuple[int, int]:
    """(bytes of whole frames, file size) of an .rrd: a recorder killed mid-write leaves a torn last frame."""
    import struct

    size = os.path.getsize(path)
    with open(path, "rb") as f:
        if f.read(4) != b"RRF2":
            raise ValueError(f"{path}: not an .rrd file")
        pos = _RRD_HEADER
        while pos + _FRAME_HEADER <= size:
            f.seek(pos)
            _, length = struct.unpack("<QQ", f.read(_FRAME_HEADER))
            if pos + _FRAME_HEADER + length > size:
                break
            pos += _FRAME_HEADER + length
        if size - pos == _FOOTER_TRAILER:  # a complete file: footer frame, then the fixed trailer
            f.seek(size - 12)
            if f.read(8) == b"RRF2FOOT":
                return size, size
    return pos, size


@contextlib.contextmanager
def readable(path):
    """The path itself, or a temporary copy without the torn last frame (the SDK reader rejects those)."""
    end, size = complete_length(path)
    if end == size:
        yield str(path)
        return
    with tempfile.TemporaryDirectory() as tmp:
        copy = os.path.join(tmp, "whole_frames.rrd")
        with open(path, "rb") as src, open(copy, "wb") as dst:
            remaining = end
            while remaining:
                chunk = src.read(min(remaining, 1 << 22))
                dst.write(chunk)
                remaining -= len(chunk)
        yield copy


def read_scalars(path, entities: list[str] | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Scalar entities of an .rrd as {entity: (t_s (rows,), values (rows, width))}, sorted by sim time.

    Uses the rerun-sdk chunk reader, which also reads files without a footer
    (a killed recorder's), so this doubles as a readability check.
    """
    import warnings

    with warnings.catch_warnings(), readable(path) as whole:
        warnings.simplefilter("ignore")  # "no footer" on a killed file is expected here
        reader = rr.chunk.RrdReader(whole)
        parts: dict[str, list] = {}
        for chunk in reader.stream():
            rb = chunk.to_record_batch()
            names = rb.schema.names
            if "Scalars:scalars" not in names or TIMELINE not in names:
                continue
            entity = chunk.entity_path.lstrip("/")
            if entities is not None and entity not in entities:
                continue
            t = rb.column(TIMELINE).cast("int64").to_numpy() * 1e-9
            s = rb.column("Scalars:scalars")
            v = s.flatten().to_numpy(zero_copy_only=False).reshape(len(s), -1)
            parts.setdefault(entity, []).append((t, v))
    out = {}
    for entity, chunks in parts.items():
        t = np.concatenate([c[0] for c in chunks])
        v = np.concatenate([c[1] for c in chunks])
        order = np.argsort(t, kind="stable")
        out[entity] = (t[order], v[order])
    return out


def entity_paths(path) -> set[str]:
    """Every entity path in an .rrd (without the leading slash)."""
    import warnings

    with warnings.catch_warnings(), readable(path) as whole:
        warnings.simplefilter("ignore")
        return {c.entity_path.lstrip("/") for c in rr.chunk.RrdReader(whole).stream()}


def repair(src, dst) -> str:
    """Rewrite a killed recording (no footer, maybe a torn last frame) as a complete, compacted file.

    Uses `rerun rrd optimize` (keeps the blueprint, adds the footer, merges the
    small chunks); falls back to the SDK's chunk stream (recording only).
    Returns a one-line description.
    """
    import subprocess
    import sys
    import warnings

    end, size = complete_length(src)
    with readable(src) as whole:
        proc = subprocess.run([sys.executable, "-m", "rerun", "rrd", "optimize", whole, "-o", str(dst)],
                              capture_output=True, text=True)
        how = "rerun rrd optimize"
        if proc.returncode != 0:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                reader = rr.chunk.RrdReader(whole)
                store = reader.recordings()[0]
                reader.stream().write_rrd(str(dst), application_id=store.application_id,
                                          recording_id=store.recording_id)
            how = "SDK chunk stream (blueprint not kept)"
    torn = f", dropped a torn last frame of {size - end} bytes" if end < size else ""
    return f"{how}{torn}"
