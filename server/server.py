"""The simulation server: one loop thread owning the Simulation, zenoh around it.

Threading model (why it is this simple): only the loop thread touches the
simulation.  Control queries arrive in bounded ring channels that the loop
polls at step boundaries.  Commands are validated where they arrive, in
zenoh's receive thread (`CommandInbox`: bounded work per message, size
checked before anything is copied), and only the merged result of the valid
ones waits for the loop: a latest-value slot the loop takes at the next step
boundary.  So a flood of bad messages costs the loop nothing, every message
is counted, and a valid command followed by garbage within one step still
applies.  Pilot liveliness changes are only recorded by their callback; the
loop acts on them.  In real time every publisher uses CongestionControl.DROP
(and zenoh_config sets wait_before_drop to 0), so a slow or stuck subscriber
never blocks the loop; replies to a querier that stopped reading were
measured not to either (tests/test_robust_consumers.py).  In lockstep states
go out with BLOCK: the client sets the pace there and must see every step.

Statuses (what `status` says, first match wins): diverged (frozen at the last
good state until reset/trim), fallback (lost pilot or command timeout:
holding the trim controls until the next valid command; paced or lockstep),
paused (lockstep via ctl/step), running (paced steps).
"""

from __future__ import annotations

import collections
import gc
import math
import threading
import time
from typing import Any, Callable

import numpy as np
import zenoh

from flexflight.server import protocol as P
from flexflight.server.realtime import DEFAULT_MAX_CATCHUP_S, Pacer, RateMeter, WorkStats, sleep_s

QUERY_QUEUE = 32
REJECTIONS_KEPT = 64  # rejection details kept for events between two loop iterations
PAUSED_POLL_S = 0.0005  # how often a paused loop looks for queries
DIAG_PERIOD_S = 1.0
MAX_EVENTS_PER_S = 20  # rejection/overrun events beyond this are summarized
STATE_PRIORITY = zenoh.Priority.INTERACTIVE_HIGH  # clients send commands at the same priority


class CommandInbox:
    """P/cmd samples validated in zenoh's receive thread; the valid ones merged for the loop.

    `on_sample` is the subscriber callback: it refuses an oversized payload
    before copying it out of zenoh, validates the rest (bounded: at most
    MAX_CMD_BYTES, nesting refused unparsed), counts every message by
    outcome, and folds valid commands into one pending update (fields of
    later commands win, as if applied one by one).  `take` hands the loop
    that update, at most once.  Never raises.
    """

    def __init__(self, spec: P.CommandSpec):
        self.spec = spec
        self._lock = threading.Lock()
        self.received = 0
        self.accepted = 0
        self.rejected = {reason: 0 for reason in P.REJECT_REASONS}
        self.last_id: int | None = None  # highest id accepted (replay guard)
        self.rejections: collections.deque = collections.deque()  # for events, at most REJECTIONS_KEPT
        self.rejections_untold = 0  # rejections beyond REJECTIONS_KEPT (summarized in the next event)
        self._values: dict[str, float] = {}
        self._id: int | None = None
        self._fresh = False

    def on_sample(self, sample: zenoh.Sample) -> None:
        try:
            payload = sample.payload
            size = len(payload)
            if size > P.MAX_CMD_BYTES:  # refuse before copying it out
                result: P.Command | P.Rejection = P.Rejection(P.REJECT_TOO_LARGE, f"{size} bytes > {P.MAX_CMD_BYTES}")
            else:
                result = P.validate_command(payload.to_bytes(), self.spec, self.last_id)
        except Exception as e:  # noqa: BLE001 - never let a payload reach zenoh's thread as an exception
            result = P.Rejection(P.REJECT_BAD_JSON, f"unreadable payload: {type(e).__name__}")
        self.offer(result)

    def offer(self, result: P.Command | P.Rejection) -> None:
        """Count one validated message; keep it if valid (also for in-process callers)."""
        with self._lock:
            self.received += 1
            if isinstance(result, P.Command) and result.id is not None and self.last_id is not None \
                    and result.id <= self.last_id:  # validated against an older last_id by a concurrent thread
                result = P.Rejection(P.REJECT_STALE_ID, f"id {result.id} not above last accepted id {self.last_id}")
            if isinstance(result, P.Rejection):
                self.rejected[result.reason] += 1
                if len(self.rejections) < REJECTIONS_KEPT:
                    self.rejections.append(result)
                else:
                    self.rejections_untold += 1
                return
            self.accepted += 1
            self._values.update(result.values)
            self._id = result.id
            if result.id is not None:
                self.last_id = result.id
            self._fresh = True

    def take(self) -> tuple[dict[str, float], int | None] | None:
        """(values, id of the latest command) accepted since the last take, or None."""
        if not self._fresh:  # unlocked peek: the common case costs no lock
            return None
        with self._lock:
            values, cmd_id = self._values, self._id
            self._values, self._id, self._fresh = {}, None, False
        return values, cmd_id

    def pop_rejections(self) -> tuple[list[P.Rejection], int]:
        with self._lock:
            out = list(self.rejections)
            self.rejections.clear()
            untold, self.rejections_untold = self.rejections_untold, 0
        return out, untold


class SimServer:
    def __init__(
        self,
        sim,
        keys: P.Keys,
        zenoh_config: zenoh.Config,
        *,
        clock: str = P.CLOCK_REALTIME,
        speed: float = 1.0,
        publish_every: int = 1,
        max_catchup_s: float = DEFAULT_MAX_CATCHUP_S,
        cmd_timeout_s: float | None = None,
        paused: bool = False,
        log: Callable[[str], None] = print,
    ):
        if publish_every < 1:
            raise ValueError("publish_every must be >= 1")
        if cmd_timeout_s is not None and not (math.isfinite(cmd_timeout_s) and cmd_timeout_s >= sim.dt):
            raise ValueError(f"cmd_timeout_s must be at least one step ({sim.dt:g} s), got {cmd_timeout_s!r}")
        self.sim = sim
        self.keys = keys
        self.zenoh_config = zenoh_config
        self.clock = clock
        self.speed = 1.0 if clock == P.CLOCK_FAST else speed
        self.publish_every = publish_every
        self.log = log
        self.rate_hz = 1.0 / sim.dt
        self.pacer = Pacer(sim.dt, clock, self.speed, max_catchup_s)
        self.spec = P.CommandSpec.from_controls((c.wire_name, c.kind) for c in sim.vehicle.controls)
        self.inbox = CommandInbox(self.spec)
        # For `info`: static, and ~20 kB of JSON for a vehicle with mode shapes (0.5 ms to encode): encoded once,
        # spliced into each reply, so info queries cost the loop no more than before.
        self._geometry = _geometry(sim.vehicle, sim.n_modes)
        self._geometry_json = b',"geometry":' + P.encode(self._geometry) if self._geometry is not None else b""

        # What `status` is made of (see the module docstring).
        self.paused = paused  # lockstep: steps only through ctl/step
        self.diverged = False  # frozen until reset/trim
        self.fallback_reason: str | None = None  # lost pilot / command timeout: holding trim
        self.fallbacks = 0
        # Lost pilot: P/pilot/** liveliness tokens seen now, recorded by zenoh's thread.
        self.pilots: set[str] = set()
        self.pilot_seen = False
        self._pilot_changes: collections.deque = collections.deque()
        # Command timeout, counted in steps (sim time, exact in lockstep).
        self.cmd_timeout_s = cmd_timeout_s
        self.cmd_timeout_steps = None if cmd_timeout_s is None else max(1, math.ceil(cmd_timeout_s / sim.dt - 1e-9))
        self.steps_since_cmd = 0

        self.stop_reason: str | None = None
        self.seq = 0
        self.cmd_id: int | None = None  # id of the last applied command
        self.last_state: dict[str, Any] | None = None
        self._since_publish = 0
        # Touch every kernel now, so the first paced step does not pay numba's
        # cache load (~0.1 s) and start with an overrun.  reset() restores the
        # trim exactly, so lockstep runs stay bit-identical.
        sim.step(1)
        sim.reset()
        snap = sim.snapshot()
        self.trim_condition = {"altitude_m": snap["altitude_m"], "mach": snap["mach"]}

        self.total_steps = 0
        self.work = WorkStats()
        self.rate = RateMeter()
        self._t_start = time.perf_counter()
        self._event_budget = MAX_EVENTS_PER_S
        self._event_budget_t = self._t_start
        self._events_suppressed = 0
        self._overruns_reported = 0
        self._slipped_reported = 0.0
        self.session: zenoh.Session | None = None

    # ------------------------------------------------------------ status
    @property
    def status(self) -> str:
        if self.diverged:
            return P.STATUS_DIVERGED
        if self.fallback_reason is not None:
            return P.STATUS_FALLBACK
        return P.STATUS_PAUSED if self.paused else P.STATUS_RUNNING

    @property
    def paced(self) -> bool:
        """Does the clock step the simulation (not lockstep, not frozen)?"""
        return not self.paused and not self.diverged

    # counters kept by the inbox (zenoh's thread), read by diag and info
    @property
    def cmds_received(self) -> int:
        return self.inbox.received

    @property
    def cmds_accepted(self) -> int:
        return self.inbox.accepted

    @property
    def cmds_rejected(self) -> dict[str, int]:
        return self.inbox.rejected

    @property
    def last_id(self) -> int | None:
        return self.inbox.last_id

    # ------------------------------------------------------------ lifecycle
    def open(self) -> None:
        """Open the session and declare every key; raises zenoh.ZError."""
        s = self.session = zenoh.open(self.zenoh_config)
        json_enc = zenoh.Encoding.APPLICATION_JSON
        self.state_pub = s.declare_publisher(
            self.keys.state,
            encoding=json_enc,
            congestion_control=zenoh.CongestionControl.DROP,
            priority=STATE_PRIORITY,
            express=False,  # batch under back-pressure (a catch-up burst), sent at once when idle
        )
        # Lockstep (paused, stepped by ctl/step): the client sets the pace, so no
        # state may be dropped -- a scripted run must see every step.  BLOCK
        # here; zenoh closes a link that stays blocked (a stuck peer).
        self.state_pub_lockstep = s.declare_publisher(
            self.keys.state,
            encoding=json_enc,
            congestion_control=zenoh.CongestionControl.BLOCK,
            priority=STATE_PRIORITY,
            express=False,
        )
        # Diag and events too: DROP, never BLOCK -- a stuck subscriber must not
        # stall the loop (they are a few messages a second; queues rarely fill).
        drop = zenoh.CongestionControl.DROP
        self.diag_pub = s.declare_publisher(self.keys.diag, encoding=json_enc, congestion_control=drop)
        self.event_pub = s.declare_publisher(self.keys.event, encoding=json_enc, congestion_control=drop)
        # Direct (not indirect): run in the receiving network thread, so a command
        # is counted and pending before any query sent after it reaches the loop
        # (lockstep: "send a command, then step" applies it first), and a
        # flooding sender is slowed by back-pressure instead of queued for.
        self.cmd_sub = s.declare_subscriber(self.keys.cmd, zenoh.handlers.Callback(self.inbox.on_sample, indirect=False))
        self.ctl_queryable = s.declare_queryable(f"{self.keys.base}/ctl/*", zenoh.handlers.RingChannel(QUERY_QUEUE))
        self.info_queryable = s.declare_queryable(self.keys.info, zenoh.handlers.RingChannel(QUERY_QUEUE))
        # history: pilots already flying when the server starts count as seen
        self.pilot_sub = s.liveliness().declare_subscriber(
            f"{self.keys.base}/pilot/**", zenoh.handlers.Callback(self._on_pilot, indirect=False), history=True)
        self.alive_token = s.liveliness().declare_token(self.keys.alive)

    def _on_pilot(self, sample: zenoh.Sample) -> None:
        """zenoh's thread: record the change, nothing more (the loop acts on it)."""
        self._pilot_changes.append((sample.kind == zenoh.SampleKind.PUT, str(sample.key_expr), time.perf_counter()))

    def request_stop(self, reason: str) -> None:
        """Ask the loop to stop at the next step boundary (signal-safe)."""
        if self.stop_reason is None:
            self.stop_reason = reason

    def close(self) -> None:
        """Say why we stop, drop the liveliness token, close the session."""
        if self.session is None:
            return
        reason = self.stop_reason or "closed"
        try:
            self._event(P.EVENT_STOPPED, f"server stopped: {reason}", force=True)
            self.alive_token.undeclare()
        finally:
            self.session.close()
            self.session = None

    # ------------------------------------------------------------ the loop
    def serve(self) -> str:
        """Run until request_stop; returns the stop reason."""
        # Everything alive now (modules, numba, the vehicle) lives for the whole run:
        # out of the collector's sight, a full collection no longer walks it (~30 ms).
        gc.collect()
        gc.freeze()
        self._publish_state()  # ready: the first state is out
        self._event(P.EVENT_STARTED, self._describe(), force=True)
        self.pacer.anchor()
        self.rate = RateMeter()
        next_diag = time.perf_counter() + DIAG_PERIOD_S
        while self.stop_reason is None:
            if self.paced:
                due = self.pacer.due()
                for _ in range(due):
                    if not self._step_once() or self.stop_reason is not None:
                        break
                self.pacer.advance(due)
                self.rate.note_drift(self.pacer.sim_minus_wall_s())
                self._report_overruns()
            else:
                self._poll_inputs()
            self._report_rejections()
            self._serve_queries()
            now = time.perf_counter()
            if now >= next_diag:
                self._publish_diag()
                if not self.paced:
                    self._publish_state()  # heartbeat: late joiners see a paused/frozen state too
                next_diag = max(next_diag + DIAG_PERIOD_S, now)
            if self.paced:
                sleep_s(min(self.pacer.seconds_to_next(), next_diag - now))
            else:
                sleep_s(PAUSED_POLL_S)
        return self.stop_reason

    def _step_once(self) -> bool:
        """Inputs, one physics step, publish. False if the sim diverged."""
        t0 = time.perf_counter()
        self._poll_inputs()
        done = self.sim.step(1)
        self.total_steps += done
        if done < 1 or not self.sim.status_ok:
            reason = self.sim.diverged_reason or "simulation stopped"
            self._diverge(f"{reason} out of the envelope" if reason in P.ENVELOPE_VARIABLES else reason, variable=reason)
            return False
        self.steps_since_cmd += 1
        if self.cmd_timeout_steps is not None and self.steps_since_cmd >= self.cmd_timeout_steps \
                and self.fallback_reason is None:
            # The step just done still flew the last command; from here on trim.
            self._enter_fallback(f"no valid command for {self.cmd_timeout_s:g} s of sim time (--cmd-timeout)")
        else:
            self._since_publish += 1
            if self._since_publish >= self.publish_every:
                self._publish_state()
        self.work.add(time.perf_counter() - t0)
        return not self.diverged  # publishing may find a non-finite output

    # ------------------------------------------------------------ inputs
    def _poll_inputs(self) -> None:
        """At a step boundary: pilot liveliness changes, then the pending command."""
        if self._pilot_changes:
            self._poll_pilots()
        taken = self.inbox.take()
        if taken is None:
            return
        values, cmd_id = taken
        self.sim.set_command(values)  # validated: known names, finite values
        self.cmd_id = cmd_id
        self.steps_since_cmd = 0
        if self.fallback_reason is not None:
            reason, self.fallback_reason = self.fallback_reason, None
            self._set_status(P.EVENT_FALLBACK_CLEARED, f"valid command (id {cmd_id}) after fallback ({reason}): flying it")

    def _poll_pilots(self) -> None:
        while self._pilot_changes:
            present, key, t_seen = self._pilot_changes.popleft()
            pilot_id = key[len(self.keys.base) + len("/pilot/"):]
            if present and key not in self.pilots:
                self.pilots.add(key)
                self.pilot_seen = True
                self._event(P.EVENT_PILOT, f"pilot {pilot_id} connected ({len(self.pilots)} present)",
                            pilot=pilot_id, present=True)
            elif not present and key in self.pilots:
                self.pilots.discard(key)
                self._event(P.EVENT_PILOT, f"pilot {pilot_id} gone ({len(self.pilots)} present)",
                            pilot=pilot_id, present=False)
                if not self.pilots:
                    self._enter_fallback(f"pilot {pilot_id} lost (its liveliness token went)",
                                         detected_after_s=time.perf_counter() - t_seen)

    def _enter_fallback(self, reason: str, **extra: Any) -> None:
        """Hold the trim controls until the next valid command."""
        if self.fallback_reason is not None:
            return
        self.fallback_reason = reason
        self.fallbacks += 1
        self.sim.hold_trim_controls()
        trim = ", ".join(f"{w} {v:.5g}" for w, v in zip(self.sim.wire_names, self.sim.trim_result.u0))
        self._set_status(P.EVENT_FALLBACK, f"fallback: {reason}; holding the trim controls ({trim}) "
                                           "until the next valid command", **extra)

    def _report_rejections(self) -> None:
        if not self.inbox.rejections and not self.inbox.rejections_untold:
            return
        rejections, untold = self.inbox.pop_rejections()
        self._events_suppressed += untold
        for r in rejections:
            self._event(P.EVENT_CMD_REJECTED, f"command rejected ({r.reason}): {r.detail}", reason=r.reason)

    # ------------------------------------------------------------ publishing
    def _publish_state(self) -> dict[str, Any] | None:
        """Publish the current state; never a NaN (a non-finite field diverges)."""
        self._since_publish = 0
        wall_time = time.time()  # lets a client tell what had been published by a given moment
        msg = P.state_message(self.seq, self.status, self.cmd_id, wall_time, self.sim.snapshot())
        try:
            payload = P.encode_state(msg)
        except P.NonFiniteError as e:
            # The kernel keeps x finite and in the envelope; this is the last line of
            # defence (an output went non-finite): freeze, and show the last good state.
            if not self.diverged:
                self._diverge(f"non-finite value in {e.path}", publish=False, variable=e.path)
            if self.last_state is None:
                return None
            msg = {**self.last_state, "seq": self.seq, "status": self.status, "wall_time": wall_time}
            payload = P.encode_state(msg)
        (self.state_pub_lockstep if self.paused else self.state_pub).put(payload)
        self.seq += 1
        self.last_state = msg
        return msg

    def _publish_diag(self) -> None:
        rate, span, max_drift = self.rate.window(self.total_steps)
        c = self.pacer.counters
        msg = P.diag_message(
            t=self.sim.t,
            uptime_s=time.perf_counter() - self._t_start,
            status=self.status,
            window_s=span,
            rate_hz=self.rate_hz,
            achieved_rate_hz=rate / self.speed,
            sim_minus_wall_s=self.pacer.sim_minus_wall_s() if self.paced else 0.0,
            max_abs_sim_minus_wall_s=max_drift,
            overruns=c.overruns,
            catchups=c.catchups,
            slipped_s=c.slipped_s,
            late_events=c.late_events,
            work_us=self.work.summary(),
            steps=self.total_steps,
            states_published=self.seq,
            cmds_received=self.cmds_received,
            cmds_accepted=self.cmds_accepted,
            cmds_rejected=dict(self.cmds_rejected),
            pilots=len(self.pilots),
            fallbacks=self.fallbacks,
        )
        try:
            self.diag_pub.put(P.encode(msg))
        except P.NonFiniteError as e:  # never on the wire; say so once a second instead
            self._event(P.EVENT_ERROR, f"diag not published: non-finite value in {e.path}")

    def _event(self, kind: str, message: str, force: bool = False, **extra: Any) -> None:
        """Publish an event; non-forced ones are rate-limited (floods summarized)."""
        now = time.perf_counter()
        if now - self._event_budget_t >= 1.0:
            self._event_budget, self._event_budget_t = MAX_EVENTS_PER_S, now
        if not force:
            if self._event_budget <= 0:
                self._events_suppressed += 1
                return
            self._event_budget -= 1
        if self._events_suppressed:
            extra["suppressed_before"] = self._events_suppressed
            self._events_suppressed = 0
        msg = P.event_message(kind, message, self.sim.t, self.status, time.time(), **extra)
        try:
            self.event_pub.put(P.encode(msg))
        except P.NonFiniteError:  # a message about a NaN must not carry one
            self.event_pub.put(P.encode(P.event_message(kind, message, 0.0, self.status, time.time())))
        if kind not in (P.EVENT_CMD_REJECTED,):
            self.log(f"[{self.keys.name}] {kind}: {message}")

    def _report_overruns(self) -> None:
        overruns = self.pacer.counters.overruns
        if overruns != self._overruns_reported:
            new = overruns - self._overruns_reported
            slipped = self.pacer.counters.slipped_s
            self._overruns_reported = overruns
            self._event(
                P.EVENT_OVERRUN,
                f"loop late beyond the catch-up bound ({new} overrun(s), {slipped:.3f} s slipped in total)",
                overruns=overruns,
                new=new,
                slipped_s=slipped - self._slipped_reported,  # this time: the stall ended just now
            )
            self._slipped_reported = slipped

    # ------------------------------------------------------------ status changes
    def _set_status(self, kind: str, message: str, publish: bool = True, **extra: Any) -> None:
        """The flags changed: publish the state (with the new status) and say why."""
        if publish:
            self._publish_state()
        self._event(kind, message, force=True, **extra)

    def _diverge(self, reason: str, publish: bool = True, variable: str | None = None) -> None:
        self.diverged = True
        self._set_status(P.EVENT_DIVERGED, f"simulation diverged: {reason}; frozen at the last good state until "
                         "reset or trim", publish, variable=variable or reason)

    # ------------------------------------------------------------ queries
    def _serve_queries(self) -> None:
        for _ in range(QUERY_QUEUE):
            query = self.info_queryable.try_recv()
            if query is None:
                break
            self._reply(query, self.info(geometry=False), splice=self._geometry_json)
        for _ in range(QUERY_QUEUE):
            query = self.ctl_queryable.try_recv()
            if query is None:
                break
            self._reply(query, self._control(query))

    def _reply(self, query: zenoh.Query, body: dict[str, Any], splice: bytes = b"") -> None:
        """Reply with `body` as JSON; `splice`: pre-encoded `,"key":value` members added to it."""
        key = str(query.key_expr)
        try:
            if "*" in key or "$" in key:
                query.reply_err(P.encode(P.reply_error(f"query one concrete key, not {key!r}")))
            else:
                try:
                    payload = P.encode(body)
                    if splice and body.get("ok"):
                        payload = payload[:-1] + splice + b"}"
                except P.NonFiniteError as e:
                    payload = P.encode(P.reply_error(f"reply held a non-finite value in {e.path}"))
                query.reply(key, payload, encoding=zenoh.Encoding.APPLICATION_JSON)
        except zenoh.ZError as e:
            self.log(f"[{self.keys.name}] could not reply to {key}: {e}")
        finally:
            query.drop()  # final reply now: the querier need not wait for a timeout

    def _control(self, query: zenoh.Query) -> dict[str, Any]:
        key = str(query.key_expr)
        control = key.rsplit("/", 1)[-1]
        handler = {
            P.CONTROL_PAUSE: self._ctl_pause,
            P.CONTROL_RESUME: self._ctl_resume,
            P.CONTROL_RESET: self._ctl_reset,
            P.CONTROL_TRIM: self._ctl_trim,
            P.CONTROL_STEP: self._ctl_step,
        }.get(control)
        if handler is None:
            return P.reply_error(f"unknown control {control[:40]!r}; known: {', '.join(P.CONTROLS)}")
        payload = query.payload
        if payload is not None and len(payload) > P.MAX_CMD_BYTES:  # refuse before copying it out
            return P.reply_error(f"request of {len(payload)} bytes > {P.MAX_CMD_BYTES}")
        try:
            return handler(payload.to_bytes() if payload is not None else b"")
        except ValueError as e:
            return P.reply_error(str(e))
        except Exception as e:  # a bad request must not stop the simulation
            self._event(P.EVENT_ERROR, f"ctl/{control} failed: {type(e).__name__}: {e}", force=True)
            return P.reply_error(f"{type(e).__name__}: {e}")

    def _ctl_pause(self, payload: bytes) -> dict[str, Any]:
        P.parse_empty_request(payload, "pause")
        if not self.paused:
            self.paused = True
            self._set_status(P.EVENT_PAUSED, f"paused at t={self.sim.t:.6f} s")
        return P.reply_ok(status=self.status, t=self.sim.t)

    def _ctl_resume(self, payload: bytes) -> dict[str, Any]:
        P.parse_empty_request(payload, "resume")
        if self.diverged:
            return P.reply_error("simulation diverged: reset or trim before resuming")
        if self.paused:
            self.paused = False
            self.pacer.anchor()  # paused time is not owed to the wall clock
            self._set_status(P.EVENT_RESUMED, f"resumed at t={self.sim.t:.6f} s")
        return P.reply_ok(status=self.status, t=self.sim.t)

    def _ctl_reset(self, payload: bytes) -> dict[str, Any]:
        P.parse_empty_request(payload, "reset")
        self.sim.reset()
        self._after_restart(P.EVENT_RESET, "reset to the initial trim")
        return P.reply_ok(status=self.status, state=self.last_state)

    def _ctl_trim(self, payload: bytes) -> dict[str, Any]:
        altitude_m, mach = P.parse_trim_request(payload)
        altitude_m = self.trim_condition["altitude_m"] if altitude_m is None else altitude_m
        mach = self.trim_condition["mach"] if mach is None else mach
        try:
            solution = self.sim.retrim(altitude_m, mach)
        except Exception as e:  # TrimError and friends: the old trim stays
            return P.reply_error(f"cannot trim at altitude {altitude_m:.6g} m, Mach {mach:.6g}: {str(e)[:300]}")
        self.trim_condition = {"altitude_m": altitude_m, "mach": mach}
        self._after_restart(P.EVENT_TRIMMED, f"re-trimmed at altitude {altitude_m:g} m, Mach {mach:g}")
        return P.reply_ok(status=self.status, trim=solution, state=self.last_state)

    def _after_restart(self, kind: str, message: str) -> None:
        """Reset or trim: not diverged any more; paused stays paused, fallback stays
        until a valid command (the sim now holds the new trim anyway)."""
        self.diverged = False
        self.cmd_id = None
        self.steps_since_cmd = 0  # the command timeout counts from here
        self.pacer.anchor()
        self._set_status(kind, message)

    def _ctl_step(self, payload: bytes) -> dict[str, Any]:
        n = P.parse_step_request(payload)
        if not self.paused or self.diverged:
            hint = "reset or trim first" if self.diverged else "call ctl/pause first"
            return P.reply_error(f"ctl/step works only while paused (status {self.status}); {hint}")
        done = 0
        while done < n and self.stop_reason is None and self._step_once():
            done += 1
        if self.diverged:
            return {**P.reply_error(f"diverged after {done} of {n} steps"), "steps": done, "state": self.last_state}
        if self._since_publish:  # the reply's state is always a published one
            self._publish_state()
        return P.reply_ok(steps=done, state=self.last_state)

    # ------------------------------------------------------------ info
    def info(self, geometry: bool = True) -> dict[str, Any]:
        """The `P/info` reply; geometry=False leaves out the (static, large) outline."""
        v = self.sim.vehicle
        fields = [{"name": n, "unit": u, "description": d} for n, u, d in P.STATE_ENVELOPE_FIELDS]
        seen = {f["name"] for f in fields}
        fields += [f for f in self.sim.fields() if f["name"] not in seen]
        return P.reply_ok(
            v=P.PROTOCOL_VERSION,
            name=self.keys.name,
            prefix=self.keys.prefix,
            vehicle=v.name,
            description=getattr(v, "description", ""),
            n_modes=self.sim.n_modes,
            modes=_mode_names(v, self.sim.n_modes),
            status=self.status,
            statuses=list(P.STATUSES),
            clock=self.clock,
            clock_modes=[*P.CLOCKS, "speed", "lockstep"],
            speed=self.speed,
            rate_hz=self.rate_hz,
            dt_s=self.sim.dt,
            publish_every=self.publish_every,
            state_rate_hz=self.rate_hz / self.publish_every,
            diag_rate_hz=1.0 / DIAG_PERIOD_S,
            state_fields=fields,
            diag_fields=[{"name": n, "unit": u, "description": d} for n, u, d in P.DIAG_FIELDS],
            controls=[
                {
                    "name": c.name,
                    "wire": c.wire_name,
                    "kind": c.kind,
                    "min": c.min,
                    "max": c.max,
                    "rate_limit": c.rate_limit,
                    "unit": "1" if c.kind == "throttle" else "rad",
                }
                for c in v.controls
            ],
            command_ranges={k: list(r) for k, r in self.spec.ranges.items()},
            reject_reasons=list(P.REJECT_REASONS),
            max_cmd_bytes=P.MAX_CMD_BYTES,
            last_cmd_id=self.last_id,
            paused=self.paused,
            fallback=self.fallback_reason,
            cmd_timeout_s=self.cmd_timeout_s,
            pilots=sorted(k[len(self.keys.base) + len("/pilot/"):] for k in self.pilots),
            trim_condition=dict(self.trim_condition),
            keys=self.keys.as_dict(),
            **({"geometry": self._geometry} if geometry else {}),
        )

    def _describe(self) -> str:
        clock = self.clock if self.speed == 1.0 else f"{self.clock} x{self.speed:g}"
        return (
            f"serving {self.sim.vehicle.name} as {self.keys.base} at {self.rate_hz:g} Hz ({clock}), "
            f"state every {self.publish_every} step(s)"
        )


def _geometry(vehicle, n_modes: int) -> dict[str, Any] | None:
    """The vehicle's outline for drawing (body axes, m), with the shapes of the modes simulated: clients on
    another machine (a recorder, a viewer) need not have the vehicle file."""
    g = getattr(vehicle, "geometry", None)
    if g is None:
        return None
    out: dict[str, Any] = {"points_m": np.asarray(g.points_m, float).tolist(),
                           "lines": [list(map(int, line)) for line in g.lines]}
    shapes = g.mode_shapes_m
    if shapes is not None and len(shapes) >= n_modes:
        out["mode_shapes_m"] = np.asarray(shapes[:n_modes], float).tolist()
    return out


def _mode_names(vehicle, n_modes: int) -> list[str]:
    names = getattr(vehicle, "mode_names", None)
    if names and len(names) == n_modes:
        return list(names)
    return [f"mode_{i + 1}" for i in range(n_modes)]
