"""Is the server there?  Its `P/alive` liveliness token, watched: for clients that outlive a server restart.

    presence = ServerPresence(client.session, client.keys)
    ...
    for alive, at in presence.changes():      # (True/False, time.monotonic()) since the last call
        say("server gone" if not alive else "server back")
    presence.wait_alive(timeout_s, stop)       # block until it is back (or stop, or timeout)

The server declares `P/alive` while it serves and withdraws it when it stops;
zenoh withdraws it for a killed server when its session's lease runs out (a
killed process's TCP connection closes at once, so that is immediate; a hung
or cut-off host takes the lease).  The subscriber is declared with history,
so a server already up counts as present from the start.  Callbacks run in
zenoh's thread and only record; the client's own thread reads `changes()`.
"""

from __future__ import annotations

import collections
import threading
import time

import zenoh

from flexflight.server import protocol as P


class ServerPresence:
    def __init__(self, session: zenoh.Session, keys: P.Keys, clock=time.monotonic, on_change=None):
        """on_change(alive: bool): called in zenoh's thread at each change (keep it short: a print)."""
        self.keys = keys
        self._on_change = on_change
        self._clock = clock
        self._alive = threading.Event()
        self._lock = threading.Lock()
        self._changes: collections.deque = collections.deque()
        self.gone_count = 0  # times the token went
        self._known = False  # seen either way yet
        self._sub = session.liveliness().declare_subscriber(keys.alive, self._on_sample, history=True)
        # The history query can come back empty on a busy link: ask once more (a reply means it is up).
        if not self._known:
            try:
                if any(r.ok is not None for r in session.liveliness().get(keys.alive, timeout=1.0)):
                    self._note(True)
            except zenoh.ZError:
                pass

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self._note(sample.kind == zenoh.SampleKind.PUT)

    def _note(self, alive: bool) -> None:
        with self._lock:
            if self._known and alive == self._alive.is_set():
                return  # a repeat (history, query and live declaration all seen)
            first = not self._known
            self._known = True
            if alive:
                self._alive.set()
            else:  # also when never seen up: a token that goes was there
                self._alive.clear()
                self.gone_count += 1
            if first and alive:
                return  # up from the start: nothing to tell
            self._changes.append((alive, self._clock()))
            back = alive and self.gone_count > 0
        if self._on_change is not None and (back or not alive):
            self._on_change(alive)

    @property
    def alive(self) -> bool:
        return self._alive.is_set()

    def changes(self) -> list[tuple[bool, float]]:
        """(alive, monotonic time) of every change since the last call, oldest first."""
        with self._lock:
            out = list(self._changes)
            self._changes.clear()
        return out

    def wait_alive(self, timeout_s: float | None = None, stop=None, poll_s: float = 0.1) -> bool:
        """Until the token is up (True), or `stop` is truthy or timeout_s passed (False)."""
        deadline = None if timeout_s is None else self._clock() + timeout_s
        while not self._alive.is_set():
            if stop:
                return False
            remaining = None if deadline is None else deadline - self._clock()
            if remaining is not None and remaining <= 0:
                return False
            self._alive.wait(poll_s if remaining is None else min(poll_s, remaining))
        return True

    def describe(self) -> str:
        return f"server {self.keys.base} gone (its {self.keys.alive} token went)"

    def close(self) -> None:
        try:
            self._sub.undeclare()
        except zenoh.ZError:
            pass
