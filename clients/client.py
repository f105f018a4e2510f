"""Client library for a flexflight server: connect, stream state, command, control.

    from flexflight.clients.client import Client
    with Client(connect=["tcp/127.0.0.1:7447"]) as c:   # name found by discovery
        c.wait_for_server(timeout_s=5)
        states = c.subscribe_state()
        c.send_command(elevator_rad=-0.02, throttle=0.6)
        s = states.wait_for(lambda s: s["cmd_id"] == c.last_cmd_id, timeout_s=1)
        c.pause(); s = c.step(100); c.resume()

Messages are plain dicts as defined in server.protocol (and docs/protocol.md).
Stream callbacks run in zenoh's threads: keep them short.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from typing import Any, Callable, Iterable

import zenoh

from flexflight.server import protocol as P
from flexflight.server.zenoh_config import client_config

DEFAULT_TIMEOUT_S = 5.0
CLIENT_PRIORITY = zenoh.Priority.INTERACTIVE_HIGH  # same lane as the server's state: keeps cmd/step order


class ClientError(RuntimeError):
    """Base of the client's errors; the message says what to check."""


class ServerNotFound(ClientError):
    pass


class ControlError(ClientError):
    """A control query failed or replied {"ok": false}; `.reply` holds the reply."""

    def __init__(self, message: str, reply: dict[str, Any] | None = None):
        super().__init__(message)
        self.reply = reply


class Stream:
    """Messages of one key, decoded, queued in arrival order; also `latest`."""

    def __init__(self, session: zenoh.Session, key: str, callback=None, maxsize: int = 0):
        self.key = key
        self.latest: dict[str, Any] | None = None
        self.count = 0
        self._queue: queue.Queue = queue.Queue(maxsize)
        self._user_callback = callback
        self._cond = threading.Condition()
        self._sub = session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            msg = json.loads(sample.payload.to_bytes())
        except ValueError:
            return  # not ours to judge: the server only sends valid JSON
        msg_arrival = time.perf_counter()
        with self._cond:
            self.latest = msg
            self.count += 1
            self._cond.notify_all()
        if self._user_callback is not None:
            self._user_callback(msg)
        else:
            try:
                self._queue.put_nowait((msg_arrival, msg))
            except queue.Full:
                pass

    def get(self, timeout_s: float | None = DEFAULT_TIMEOUT_S) -> dict[str, Any]:
        """Next message in order; raises queue.Empty on timeout."""
        return self._queue.get(timeout=timeout_s)[1]

    def get_timed(self, timeout_s: float | None = DEFAULT_TIMEOUT_S) -> tuple[float, dict[str, Any]]:
        """(perf_counter at arrival, message)."""
        return self._queue.get(timeout=timeout_s)

    def drain(self) -> list[dict[str, Any]]:
        """Every queued message, oldest first, without waiting."""
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait()[1])
            except queue.Empty:
                return out

    def wait_for(self, predicate: Callable[[dict[str, Any]], bool], timeout_s: float = DEFAULT_TIMEOUT_S) -> dict[str, Any]:
        """First queued message (consuming the queue) matching predicate."""
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"no message on {self.key} matched within {timeout_s:g} s")
            try:
                msg = self.get(remaining)
            except queue.Empty:
                continue
            if predicate(msg):
                return msg

    def wait_latest(self, timeout_s: float = DEFAULT_TIMEOUT_S) -> dict[str, Any]:
        """The latest message, waiting for the first one if none came yet."""
        with self._cond:
            if not self._cond.wait_for(lambda: self.latest is not None, timeout_s):
                raise TimeoutError(f"no message on {self.key} within {timeout_s:g} s")
            return self.latest

    def close(self) -> None:
        try:
            self._sub.undeclare()
        except zenoh.ZError:
            pass


class Client:
    """One zenoh session talking to one server, P = {prefix}/{name}.

    name=None discovers the server: if exactly one is alive under prefix,
    that one (waiting up to timeout_s for it to appear).
    """

    def __init__(
        self,
        connect: Iterable[str] | None = None,
        *,
        prefix: str = P.DEFAULT_PREFIX,
        name: str | None = None,
        zenoh_config: str | None = None,
        timeout_s: float = DEFAULT_TIMEOUT_S,
        lease_ms: int | None = None,
    ):
        self.connect = list(connect) if connect else None
        self.timeout_s = timeout_s
        self.prefix = P.check_key_chunks(prefix, "prefix")
        self.session = self._open(client_config(connect=self.connect, config_file=zenoh_config, lease_ms=lease_ms),
                                  timeout_s)
        self._streams: list[Stream] = []
        self._id_lock = threading.Lock()
        self._last_id = 0
        self.last_cmd_id: int | None = None
        try:
            self.keys = P.Keys(prefix, name if name is not None else self._discover(timeout_s))
        except BaseException:
            self.session.close()
            raise

    # ------------------------------------------------------------ connection
    def _open(self, config: zenoh.Config, timeout_s: float) -> zenoh.Session:
        """Open the session, retrying until timeout_s: the server may be starting."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                return zenoh.open(config)
            except zenoh.ZError as e:
                if time.monotonic() >= deadline:
                    raise ServerNotFound(
                        f"cannot connect to {self._where()} within {timeout_s:g} s ({str(e).split(' at ')[0]}): "
                        "is `flexflight serve` running there? check --connect"
                    ) from None
            time.sleep(0.1)

    def _where(self) -> str:
        return ", ".join(self.connect or [P.DEFAULT_ENDPOINT])

    def alive_servers(self, timeout_s: float = 1.0) -> list[str]:
        """Names of the servers whose liveliness token is up under the prefix."""
        names = []
        for reply in self.session.liveliness().get(P.alive_selector(self.prefix), timeout=timeout_s):
            if reply.ok is not None:
                names.append(P.name_from_alive_key(str(reply.ok.key_expr), self.prefix))
        return sorted(set(names))

    def _discover(self, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while True:
            names = self.alive_servers(timeout_s=min(1.0, max(0.1, deadline - time.monotonic())))
            if len(names) == 1:
                return names[0]
            if len(names) > 1:
                raise ServerNotFound(f"several servers under {self.prefix!r} ({', '.join(names)}): choose one with --name")
            if time.monotonic() >= deadline:
                raise ServerNotFound(self._not_found_message(f"{self.prefix}/*", timeout_s))
            time.sleep(0.1)

    def _not_found_message(self, what: str, timeout_s: float) -> str:
        return (
            f"no flexflight server {what} answered via {self._where()} within {timeout_s:g} s: "
            "is `flexflight serve` running there? check --connect, --prefix and --name"
        )

    def wait_for_server(self, timeout_s: float | None = None) -> None:
        """Block until the server's liveliness token is seen; ServerNotFound after timeout."""
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        while True:
            replies = self.session.liveliness().get(self.keys.alive, timeout=min(1.0, max(0.1, timeout_s)))
            if any(r.ok is not None for r in replies):
                return
            if time.monotonic() >= deadline:
                raise ServerNotFound(self._not_found_message(self.keys.base, timeout_s))
            time.sleep(0.05)

    def is_alive(self, timeout_s: float = 1.0) -> bool:
        return any(r.ok is not None for r in self.session.liveliness().get(self.keys.alive, timeout=timeout_s))

    def watch_alive(self, callback: Callable[[bool], None]):
        """callback(True/False) when the server's token appears/goes; returns the subscriber."""
        return self.session.liveliness().declare_subscriber(
            self.keys.alive, lambda s: callback(s.kind == zenoh.SampleKind.PUT), history=True
        )

    # ------------------------------------------------------------ streams
    def subscribe(self, key: str, callback=None, maxsize: int = 0) -> Stream:
        stream = Stream(self.session, key, callback, maxsize)
        self._streams.append(stream)
        return stream

    def subscribe_state(self, callback=None, maxsize: int = 0) -> Stream:
        return self.subscribe(self.keys.state, callback, maxsize)

    def subscribe_diag(self, callback=None) -> Stream:
        return self.subscribe(self.keys.diag, callback)

    def subscribe_events(self, callback=None) -> Stream:
        return self.subscribe(self.keys.event, callback)

    # ------------------------------------------------------------ commands
    def next_command_id(self) -> int:
        """Increasing ids across restarts: microseconds since the epoch (< 2^53)."""
        with self._id_lock:
            self._last_id = max(self._last_id + 1, time.time_ns() // 1000)
            return self._last_id

    def send_command(
        self,
        *,
        elevator_rad: float | None = None,
        throttle: float | None = None,
        cmd_id: int | None | bool = True,
        **controls: float,
    ) -> int | None:
        """Send a command; fields left None keep their value at the server.

        cmd_id=True (default) picks the next increasing id, an int uses that
        id, None/False sends none.  Other controls by wire name (`rudder_rad=`).
        Returns the id sent (see `last_cmd_id`).
        """
        values = dict(controls)
        if elevator_rad is not None:
            values[P.ELEVATOR] = elevator_rad
        if throttle is not None:
            values[P.THROTTLE] = throttle
        if cmd_id is True:
            cmd_id = self.next_command_id()
        elif cmd_id is False:
            cmd_id = None
        self.send_raw(P.command_payload(values, cmd_id))
        self.last_cmd_id = cmd_id
        return cmd_id

    def send_raw(self, payload: bytes) -> None:
        """Put any bytes on P/cmd (tests of the server's validation use this).

        BLOCK, not zenoh's default DROP for puts: a command is tiny and rare
        next to the state stream, and a pilot input silently dropped under a
        momentary congestion is worse than a put that waits a moment.
        """
        self.session.put(
            self.keys.cmd, payload, encoding=zenoh.Encoding.APPLICATION_JSON, priority=CLIENT_PRIORITY, express=True,
            congestion_control=zenoh.CongestionControl.BLOCK,
        )

    # ------------------------------------------------------------ queries
    def query(self, key: str, payload: dict[str, Any] | None = None, timeout_s: float | None = None) -> dict[str, Any]:
        """One query, its first reply decoded; ControlError if none or not ok."""
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        kwargs: dict[str, Any] = {"timeout": timeout_s, "priority": CLIENT_PRIORITY}
        if payload is not None:
            kwargs["payload"] = P.encode(payload)
            kwargs["encoding"] = zenoh.Encoding.APPLICATION_JSON
        for reply in self.session.get(key, **kwargs):
            if reply.ok is None:
                raise ControlError(f"{key} replied with an error: {reply.err.payload.to_string()}")
            body = json.loads(reply.ok.payload.to_bytes())
            if not body.get("ok", False):
                raise ControlError(f"{key}: {body.get('error', 'failed')}", body)
            return body
        raise ControlError(f"no reply from {key} within {timeout_s:g} s: {self._not_found_message(self.keys.base, timeout_s)}")

    def control(self, control: str, payload: dict[str, Any] | None = None, timeout_s: float | None = None) -> dict[str, Any]:
        return self.query(self.keys.ctl(control), payload, timeout_s)

    def info(self, timeout_s: float | None = None) -> dict[str, Any]:
        return self.query(self.keys.info, None, timeout_s)

    def pause(self) -> dict[str, Any]:
        return self.control(P.CONTROL_PAUSE)

    def resume(self) -> dict[str, Any]:
        return self.control(P.CONTROL_RESUME)

    def reset(self) -> dict[str, Any]:
        """Back to the initial trim; returns the reply (with `state`)."""
        return self.control(P.CONTROL_RESET)

    def trim(self, altitude_m: float | None = None, mach: float | None = None, timeout_s: float | None = None) -> dict[str, Any]:
        """Re-trim there and reset to it; the reply carries `trim` (the solution)."""
        payload = {k: v for k, v in (("altitude_m", altitude_m), ("mach", mach)) if v is not None}
        return self.control(P.CONTROL_TRIM, payload, timeout_s)

    def step(self, n: int = 1, timeout_s: float | None = None) -> dict[str, Any]:
        """Lockstep (server paused): advance n steps; returns the resulting state."""
        return self.control(P.CONTROL_STEP, {"n": int(n)}, timeout_s)["state"]

    def wind(self, settings: dict[str, Any] | None = None, timeout_s: float | None = None) -> dict[str, Any]:
        """Set (or with None read) the air: server/wind_request.py; returns the settings in use."""
        return self.control(P.CONTROL_WIND, settings or {}, timeout_s)["wind"]

    # ------------------------------------------------------------ lifetime
    def close(self) -> None:
        for stream in self._streams:
            stream.close()
        self._streams.clear()
        if not self.session.is_closed():
            self.session.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
