"""Test helper: a real `flexflight router` process (optionally inside a network namespace)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from tests.conftest import REPO

READY_TIMEOUT_S = 30.0


@dataclass
class RouterHandle:
    proc: subprocess.Popen
    endpoint: str
    log_path: Path

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 10.0) -> int:
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
                return self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
        return self.proc.wait(timeout_s)


def start_router(log_dir: Path, endpoint: str, *extra: str, prefix_argv: list[str] | None = None,
                 listen: bool = True) -> RouterHandle:
    """`flexflight router --listen endpoint ...`; waits for its ready line.

    prefix_argv: e.g. ["ip", "netns", "exec", NS] to run it in a namespace.
    listen: False when a --zenoh-config file gives the endpoint.
    """
    argv = [*(prefix_argv or []), sys.executable, "-m", "flexflight.server.cli", "router"]
    argv += (["--listen", endpoint] if listen else []) + list(extra)
    log_path = log_dir / f"router-{uuid.uuid4().hex[:6]}.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen(argv, cwd=REPO, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
    handle = RouterHandle(proc, endpoint, log_path)
    deadline = time.monotonic() + READY_TIMEOUT_S
    while "ready" not in handle.log_text():
        if not handle.running() or time.monotonic() > deadline:
            handle.stop(signal.SIGKILL)
            raise RuntimeError(f"router not ready:\n{handle.log_text()[-2000:]}")
        time.sleep(0.05)
    return handle
