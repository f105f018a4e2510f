"""Lockstep helper for tests: a command that has surely reached the server before the next ctl/step.

A command travels on P/cmd and a step request on P/ctl/step; nothing orders
the two at the server, so a loaded machine can let the step run first.
`send_confirmed` waits until the server's own counter (P/diag
`cmds_accepted`, published once a second also while paused) shows it.
"""

from __future__ import annotations

import time


def send_confirmed(client, timeout_s: float = 10.0, **controls) -> int:
    diag = client.subscribe(client.keys.diag)
    try:
        before = diag.get(timeout_s)["cmds_accepted"]
        cmd_id = client.send_command(**controls)
        deadline = time.monotonic() + timeout_s
        while diag.get(max(0.1, deadline - time.monotonic()))["cmds_accepted"] <= before:
            if time.monotonic() > deadline:
                raise AssertionError(f"command {controls} not accepted within {timeout_s} s")
        return cmd_id
    finally:
        diag.close()
