"""Fixtures: a real `flexflight serve` process on a free port (helpers in tests/helpers.py).

    def test_something(server_process):
        srv = server_process(name="b1")            # waits until the first state is out
        with srv.client() as c:                    # a clients.client.Client on srv's endpoint
            ...
        srv.cli_args()                             # ["--connect", ..., "--prefix", ..., "--name", ...]

Each server gets its own loopback port and a unique key prefix, so tests never
hear each other.  Servers are always stopped (SIGTERM, then SIGKILL) when the
test ends, pass or fail.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from tests.helpers import REPO, ServerHandle, all_finite, free_port, kill_group, start_server  # noqa: F401 - also reachable from conftest

def _server_factory(log_dir: Path):
    handles: list[ServerHandle] = []

    def start(*extra_args: str, **kwargs) -> ServerHandle:
        handle = start_server(log_dir, *extra_args, **kwargs)
        handles.append(handle)
        return handle

    def stop_all() -> None:
        for handle in handles:
            try:
                handle.stop()
            except Exception:
                try:
                    os.killpg(handle.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass

    return start, stop_all


@pytest.fixture
def server_process(tmp_path):
    """Factory: server_process(*extra_args, name=..., prefix=..., wait=True) -> ServerHandle."""
    start, stop_all = _server_factory(tmp_path)
    try:
        yield start
    finally:
        stop_all()


@pytest.fixture(scope="module")
def module_server_process(tmp_path_factory):
    """Same factory, servers shared by a module's tests (for read-only tests)."""
    start, stop_all = _server_factory(tmp_path_factory.mktemp("servers"))
    try:
        yield start
    finally:
        stop_all()
