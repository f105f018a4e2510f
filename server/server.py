"""The simulation server: one loop thread owning the Simulation, zenoh around it.

Threading model (why it is this simple): zenoh delivers commands and control
queries into bounded ring channels in its own threads, without running any
Python; the loop thread polls those channels at step boundaries.  So every
command is read inside the step that applies it, no lock guards the
simulation, and a flood of messages costs zenoh ring slots, not loop time.
Every publisher uses CongestionControl.DROP, so a slow subscriber can never
block the loop.

Statuses: running (paced steps), paused (lockstep via ctl/step), diverged
(frozen at the last good state until reset/trim), fallback (reserved for
the lost-pilot mode).
"""

from __future__ import annotations

import time
from typing import Any, Callable

import zenoh

from server import protocol as P
from server.realtime import DEFAULT_MAX_CATCHUP_S, Pacer, RateMeter, WorkStats, sleep_s

CMD_QUEUE = 64  # commands kept between two steps; older ones are overwritten
QUERY_QUEUE = 32
PAUSED_POLL_S = 0.0005  # how often a paused loop looks for queries
DIAG_PERIOD_S = 1.0
MAX_EVENTS_PER_S = 20  # rejection/overrun events beyond this are summarized
STATE_PRIORITY = zenoh.Priority.INTERACTIVE_HIGH  # clients send commands at the same priority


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
        log: Callable[[str], None] = print,
    ):
        if publish_every < 1:
            raise ValueError("publish_every must be >= 1")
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

        self.status = P.STATUS_RUNNING
        self._status_before_divergence = P.STATUS_RUNNING
        self.stop_reason: str | None = None
        self.seq = 0
        self.cmd_id: int | None = None  # id of the last applied command
        self.last_id: int | None = None  # highest id accepted (replay guard)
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
        self.cmds_received = 0
        self.cmds_accepted = 0
        self.cmds_rejected = {reason: 0 for reason in P.REJECT_REASONS}
        self.work = WorkStats()
        self.rate = RateMeter()
        self._t_start = time.perf_counter()
        self._event_budget = MAX_EVENTS_PER_S
        self._event_budget_t = self._t_start
        self._events_suppressed = 0
        self._overruns_reported = 0
        self.session: zenoh.Session | None = None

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
        # Diag and events too: DROP, never BLOCK -- a stuck subscriber must not
        # stall the loop (they are a few messages a second; queues rarely fill).
        drop = zenoh.CongestionControl.DROP
        self.diag_pub = s.declare_publisher(self.keys.diag, encoding=json_enc, congestion_control=drop)
        self.event_pub = s.declare_publisher(self.keys.event, encoding=json_enc, congestion_control=drop)
        self.cmd_sub = s.declare_subscriber(self.keys.cmd, zenoh.handlers.RingChannel(CMD_QUEUE))
        self.ctl_queryable = s.declare_queryable(f"{self.keys.base}/ctl/*", zenoh.handlers.RingChannel(QUERY_QUEUE))
        self.info_queryable = s.declare_queryable(self.keys.info, zenoh.handlers.RingChannel(QUERY_QUEUE))
        self.alive_token = s.liveliness().declare_token(self.keys.alive)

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
        self._publish_state()  # ready: the first state is out
        self._event(P.EVENT_STARTED, self._describe(), force=True)
        self.pacer.anchor()
        self.rate = RateMeter()
        next_diag = time.perf_counter() + DIAG_PERIOD_S
        while self.stop_reason is None:
            if self.status == P.STATUS_RUNNING:
                due = self.pacer.due()
                for _ in range(due):
                    if not self._step_once() or self.stop_reason is not None:
                        break
                self.pacer.advance(due)
                self.rate.note_drift(self.pacer.sim_minus_wall_s())
                self._report_overruns()
            else:
                self._drain_commands()
            self._serve_queries()
            now = time.perf_counter()
            if now >= next_diag:
                self._publish_diag()
                if self.status != P.STATUS_RUNNING:
                    self._publish_state()  # heartbeat: late joiners see a paused/frozen state too
                next_diag = max(next_diag + DIAG_PERIOD_S, now)
            if self.status == P.STATUS_RUNNING:
                sleep_s(min(self.pacer.seconds_to_next(), next_diag - now))
            else:
                sleep_s(PAUSED_POLL_S)
        return self.stop_reason

    def _step_once(self) -> bool:
        """Commands, one physics step, publish. False if the sim diverged."""
        t0 = time.perf_counter()
        self._drain_commands()
        done = self.sim.step(1)
        self.total_steps += done
        if done < 1 or not self.sim.status_ok:
            self._diverge(self.sim.diverged_reason or "simulation stopped")
            return False
        self._since_publish += 1
        if self._since_publish >= self.publish_every:
            self._publish_state()
        self.work.add(time.perf_counter() - t0)
        return True

    # ------------------------------------------------------------ commands
    def _drain_commands(self) -> None:
        for _ in range(CMD_QUEUE):
            sample = self.cmd_sub.try_recv()
            if sample is None:
                return
            self.cmds_received += 1
            payload = sample.payload
            if len(payload) > P.MAX_CMD_BYTES:  # refuse before copying it out
                self._reject(P.Rejection(P.REJECT_TOO_LARGE, f"{len(payload)} bytes > {P.MAX_CMD_BYTES}"))
                continue
            result = P.validate_command(payload.to_bytes(), self.spec, self.last_id)
            if isinstance(result, P.Rejection):
                self._reject(result)
                continue
            self.sim.set_command(result.values)
            self.cmd_id = result.id
            if result.id is not None:
                self.last_id = result.id
            self.cmds_accepted += 1

    def _reject(self, rejection: P.Rejection) -> None:
        self.cmds_rejected[rejection.reason] += 1
        self._event(
            P.EVENT_CMD_REJECTED, f"command rejected ({rejection.reason}): {rejection.detail}", reason=rejection.reason
        )

    # ------------------------------------------------------------ publishing
    def _publish_state(self) -> dict[str, Any] | None:
        """Publish the current state; never a NaN (a non-finite field diverges)."""
        self._since_publish = 0
        msg = P.state_message(self.seq, self.status, self.cmd_id, self.sim.snapshot())
        try:
            payload = P.encode_state(msg)
        except P.NonFiniteError as e:
            if self.status != P.STATUS_DIVERGED:
                self._diverge(f"non-finite value in {e.path}", publish=False)
            return None
        self.state_pub.put(payload)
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
            sim_minus_wall_s=self.pacer.sim_minus_wall_s() if self.status == P.STATUS_RUNNING else 0.0,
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
        )
        self.diag_pub.put(P.encode(msg))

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
            self._overruns_reported = overruns
            self._event(
                P.EVENT_OVERRUN,
                f"loop late beyond the catch-up bound ({new} overrun(s), {self.pacer.counters.slipped_s:.3f} s slipped in total)",
                overruns=overruns,
            )

    # ------------------------------------------------------------ status changes
    def _set_status(self, status: str, kind: str, message: str, publish: bool = True) -> None:
        self.status = status
        if publish:
            self._publish_state()
        self._event(kind, message, force=True)

    def _diverge(self, reason: str, publish: bool = True) -> None:
        self._status_before_divergence = self.status
        self._set_status(P.STATUS_DIVERGED, P.EVENT_DIVERGED, f"simulation diverged: {reason}; frozen until reset or trim", publish)

    def _restart_status(self) -> str:
        """After reset/trim: paused stays paused, diverged goes back to what it
        was (a lockstep client stays in lockstep), anything else runs."""
        status = self._status_before_divergence if self.status == P.STATUS_DIVERGED else self.status
        return P.STATUS_PAUSED if status == P.STATUS_PAUSED else P.STATUS_RUNNING

    # ------------------------------------------------------------ queries
    def _serve_queries(self) -> None:
        for _ in range(QUERY_QUEUE):
            query = self.info_queryable.try_recv()
            if query is None:
                break
            self._reply(query, self.info())
        for _ in range(QUERY_QUEUE):
            query = self.ctl_queryable.try_recv()
            if query is None:
                break
            self._reply(query, self._control(query))

    def _reply(self, query: zenoh.Query, body: dict[str, Any]) -> None:
        key = str(query.key_expr)
        try:
            if "*" in key or "$" in key:
                query.reply_err(P.encode(P.reply_error(f"query one concrete key, not {key!r}")))
            else:
                try:
                    payload = P.encode(body)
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
            return P.reply_error(f"unknown control {control!r}; known: {', '.join(P.CONTROLS)}")
        payload = query.payload.to_bytes() if query.payload is not None else b""
        try:
            return handler(payload)
        except ValueError as e:
            return P.reply_error(str(e))
        except Exception as e:  # a bad request must not stop the simulation
            self._event(P.EVENT_ERROR, f"ctl/{control} failed: {type(e).__name__}: {e}", force=True)
            return P.reply_error(f"{type(e).__name__}: {e}")

    def _ctl_pause(self, payload: bytes) -> dict[str, Any]:
        if self.status == P.STATUS_RUNNING:
            self._set_status(P.STATUS_PAUSED, P.EVENT_PAUSED, f"paused at t={self.sim.t:.6f} s")
        return P.reply_ok(status=self.status, t=self.sim.t)

    def _ctl_resume(self, payload: bytes) -> dict[str, Any]:
        if self.status == P.STATUS_DIVERGED:
            return P.reply_error("simulation diverged: reset or trim before resuming")
        if self.status == P.STATUS_PAUSED:
            self.pacer.anchor()  # paused time is not owed to the wall clock
            self._set_status(P.STATUS_RUNNING, P.EVENT_RESUMED, f"resumed at t={self.sim.t:.6f} s")
        return P.reply_ok(status=self.status, t=self.sim.t)

    def _ctl_reset(self, payload: bytes) -> dict[str, Any]:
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
            return P.reply_error(f"cannot trim at altitude {altitude_m:g} m, Mach {mach:g}: {e}")
        self.trim_condition = {"altitude_m": altitude_m, "mach": mach}
        self._after_restart(P.EVENT_TRIMMED, f"re-trimmed at altitude {altitude_m:g} m, Mach {mach:g}")
        return P.reply_ok(status=self.status, trim=solution, state=self.last_state)

    def _after_restart(self, kind: str, message: str) -> None:
        self.cmd_id = None
        self.pacer.anchor()
        self._set_status(self._restart_status(), kind, message)

    def _ctl_step(self, payload: bytes) -> dict[str, Any]:
        n = P.parse_step_request(payload)
        if self.status != P.STATUS_PAUSED:
            return P.reply_error(f"ctl/step works only while paused (status {self.status}); call ctl/pause first")
        done = 0
        while done < n and self.stop_reason is None and self._step_once():
            done += 1
        if self.status == P.STATUS_DIVERGED:
            return {**P.reply_error(f"diverged after {done} of {n} steps"), "steps": done, "state": self.last_state}
        if self._since_publish:  # the reply's state is always a published one
            self._publish_state()
        return P.reply_ok(steps=done, state=self.last_state)

    # ------------------------------------------------------------ info
    def info(self) -> dict[str, Any]:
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
            trim_condition=dict(self.trim_condition),
            keys=self.keys.as_dict(),
        )

    def _describe(self) -> str:
        clock = self.clock if self.speed == 1.0 else f"{self.clock} x{self.speed:g}"
        return (
            f"serving {self.sim.vehicle.name} as {self.keys.base} at {self.rate_hz:g} Hz ({clock}), "
            f"state every {self.publish_every} step(s)"
        )


def _mode_names(vehicle, n_modes: int) -> list[str]:
    names = getattr(vehicle, "mode_names", None)
    if names and len(names) == n_modes:
        return list(names)
    return [f"mode_{i + 1}" for i in range(n_modes)]
