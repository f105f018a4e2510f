"""Link health as the pilot sees it: state age and rate, command rate, echo latency."""

from __future__ import annotations

import collections
import threading
import time


class LinkHealth:
    """State age and rate, command echo latency and rate."""

    def __init__(self):
        self.arrivals: collections.deque = collections.deque(maxlen=2000)
        self.cmd_times: collections.deque = collections.deque(maxlen=500)
        self.sent: dict[int, float] = {}
        self.echo_ms: float | None = None
        self.last_state_wall: float | None = None
        self._lock = threading.Lock()

    def on_state(self, state: dict) -> None:
        now = time.monotonic()
        self.arrivals.append(now)
        self.last_state_wall = now
        with self._lock:
            sent = self.sent.pop(state.get("cmd_id"), None) if state.get("cmd_id") is not None else None
            if sent is not None:
                self.echo_ms = 1e3 * (now - sent)
                for k in [k for k in self.sent if k < state["cmd_id"]]:
                    del self.sent[k]

    def on_sent(self, cmd_id: int) -> None:
        now = time.monotonic()
        self.cmd_times.append(now)
        with self._lock:
            self.sent[cmd_id] = now
            if len(self.sent) > 500:
                self.sent.pop(next(iter(self.sent)))

    @staticmethod
    def _rate(times) -> float:
        now = time.monotonic()
        return float(sum(1 for t in list(times) if now - t <= 1.0))

    def state_rate_hz(self) -> float:
        return self._rate(self.arrivals)

    def cmd_rate_hz(self) -> float:
        return self._rate(self.cmd_times)

    def age_ms(self) -> float | None:
        return None if self.last_state_wall is None else 1e3 * (time.monotonic() - self.last_state_wall)
