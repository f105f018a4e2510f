"""Who may command: `serve --secure` with real zenoh sessions on 127.0.0.1.

A real server process runs with a configuration from `gen-secure-config`
(user/password dictionary, ACL deny by default).  Attackers are real zenoh
sessions (peer or client mode); what reached the server is read by an
authorized observer from the server's own counters: `P/diag` cmds_received /
cmds_accepted and the `cmd_id` of every state.  Each count ends with a
sentinel command from the pilot, so "0 applied" means "the server had
applied the later pilot command and still counted none of the attacker's".
A control test runs the same attacks against a server without --secure and
sees them all land, so these counts can fail.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest
import zenoh

from flexflight.clients.client import ClientError, ControlError
from flexflight.server import gen_secure_config as G
from flexflight.server import protocol as P
from tests.helpers import REPO, free_port, start_server

pytestmark = pytest.mark.timeout(90)

N_ATTACK = 50  # commands per attack
N_PILOT = 100  # pilot commands that must all arrive
PILOT_PERIOD_S = 0.02  # the pilot station's rate (clients/pilot/: 50 Hz)
NAME = "secplane"


def load_json5(path: Path) -> dict:
    """Our generated files: JSON behind `//` comment lines."""
    return json.loads("".join(line for line in path.read_text().splitlines(True) if not line.startswith("//")))


def raw_session(endpoint: str, mode: str = "peer", user: str | None = None, password: str | None = None, tls: dict | None = None):
    """A bare zenoh session (no flexflight client code) connecting to endpoint."""
    config = {
        "mode": mode,
        "connect": {"endpoints": [endpoint]},
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    if user is not None:
        config["transport"] = {"auth": {"usrpwd": {"user": user, "password": password}}}
    if tls is not None:
        config.setdefault("transport", {})["link"] = {"tls": tls}
    return zenoh.open(zenoh.Config.from_json5(json.dumps(config)))


class Watch:
    """An authorized observer: every state's cmd_id and the diag counters."""

    def __init__(self, handle, observer_config: Path):
        self.client = handle.client(zenoh_config=str(observer_config))
        self.cmd_ids: set[int] = set()
        self.forged = 0
        self._lock = threading.Lock()
        self.states = self.client.subscribe_state()
        self.client.subscribe_state(callback=self._note)
        self.diag = self.client.subscribe_diag()

    def _note(self, state: dict) -> None:
        with self._lock:
            if "seq" not in state:  # not the server's: a put someone routed onto P/state
                self.forged += 1
            self.cmd_ids.add(state.get("cmd_id"))

    def seen(self, ids) -> int:
        with self._lock:
            return len(self.cmd_ids & set(ids))

    def fresh_diag(self) -> dict:
        self.diag.drain()
        return self.diag.wait_for(lambda d: "cmds_received" in d, timeout_s=5.0)

    def close(self) -> None:
        self.client.close()


def count_commands(watch: Watch, pilot, attack) -> tuple[int, int]:
    """(received, accepted) by the server during attack(), the pilot's sentinel excluded."""
    before = watch.fresh_diag()
    attack()
    time.sleep(0.3)  # let anything in flight land before the sentinel
    sentinel = pilot.send_command(throttle=0.62)
    applied = watch.states.wait_for(lambda s: s.get("cmd_id") == sentinel, timeout_s=5.0)
    after = watch.diag.wait_for(lambda d: "cmds_received" in d and d["t"] >= applied["t"], timeout_s=5.0)
    return (
        after["cmds_received"] - before["cmds_received"] - 1,
        after["cmds_accepted"] - before["cmds_accepted"] - 1,
    )


def commands_from_session(watch: Watch, pilot, handle, session_args: tuple, ids: list[int],
                          settle_s: float = 0.0, how: str = "put") -> tuple[int, int]:
    """count_commands for `ids` sent to P/cmd from a fresh raw_session(handle.endpoint, *session_args).

    how: "put" (session.put each) or "publisher" (one declared publisher, z_pub's way).
    """
    session = raw_session(handle.endpoint, *session_args)
    send = put_commands if how == "put" else lambda *a: publish_commands(*a, match_timeout_s=0.5)
    try:
        time.sleep(settle_s)
        return count_commands(watch, pilot, lambda: send(session, handle.keys.cmd, ids))
    finally:
        session.close()


def attack_ids(n: int = N_ATTACK) -> list[int]:
    """Increasing ids below any later pilot id (so one applied would not lock the pilot out)."""
    base = time.time_ns() // 1000 - 10 * n
    return list(range(base, base + n))


def put_commands(session, key: str, ids: list[int]) -> None:
    for cmd_id in ids:
        session.put(key, P.command_payload({P.THROTTLE: 0.55}, cmd_id))
        time.sleep(0.002)


def publish_commands(session, key: str, ids: list[int], match_timeout_s: float = 2.0) -> bool:
    """As zenoh's z_pub does: one declared publisher, put repeatedly. Returns whether it matched."""
    publisher = session.declare_publisher(key)
    try:
        deadline = time.monotonic() + match_timeout_s
        while not publisher.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.02)
        matched = publisher.matching_status.matching
        for cmd_id in ids:
            publisher.put(P.command_payload({P.THROTTLE: 0.55}, cmd_id))
            time.sleep(0.002)
        return matched
    finally:
        publisher.undeclare()


def wait_ready(handle, config: Path, timeout_s: float = 120.0) -> None:
    """conftest's wait_ready, with credentials (an anonymous probe is refused)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not handle.running():
            raise RuntimeError(f"secure server exited with {handle.proc.returncode}:\n{handle.log_text()[-3000:]}")
        try:
            with handle.client(zenoh_config=str(config), timeout_s=2.0) as c:
                c.wait_for_server(2.0)
                c.info(timeout_s=2.0)
                return
        except ClientError:
            time.sleep(0.2)
    handle.stop()
    raise RuntimeError(f"secure server not ready within {timeout_s:g} s:\n{handle.log_text()[-3000:]}")


def start_secure(log_dir: Path, cfg_dir: Path, tls: bool = False):
    prefix = f"ffsec-{uuid.uuid4().hex[:8]}"
    keys = P.Keys(prefix, NAME)
    endpoint = f"{'tls' if tls else 'tcp'}/127.0.0.1:{free_port()}"
    G.generate(cfg_dir, keys, [endpoint], tls=tls)
    handle = start_server(
        log_dir, "--secure", "--zenoh-config", str(cfg_dir / "server.json5"),
        name=NAME, prefix=prefix, wait=False, endpoint=endpoint,
    )  # fmt: skip
    try:
        wait_ready(handle, cfg_dir / "observer.json5")
    except BaseException:
        handle.stop()
        raise
    return handle


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    """One --secure server, its config directory, a pilot client and an observer watch."""
    root = tmp_path_factory.mktemp("secure")
    handle = start_secure(root, root / "cfg")
    pilot = watch = None
    try:
        pilot = handle.client(zenoh_config=str(root / "cfg" / "pilot.json5"))
        watch = Watch(handle, root / "cfg" / "observer.json5")
        watch.states.get(5.0)
        yield handle, root / "cfg", pilot, watch
    finally:
        for c in (watch, pilot):
            if c is not None:
                c.close()
        handle.stop()


def creds(cfg: Path, role: str) -> tuple[str, str]:
    usrpwd = load_json5(cfg / f"{role}.json5")["transport"]["auth"]["usrpwd"]
    return usrpwd["user"], usrpwd["password"]


# ---------------------------------------------------------------- the pilot
def test_pilot_commands_all_arrive(secure):
    _, _, pilot, watch = secure
    ids: list[int] = []

    def fly():
        for i in range(N_PILOT):
            ids.append(pilot.send_command(throttle=0.5 + 0.002 * i))
            time.sleep(PILOT_PERIOD_S)

    received, accepted = count_commands(watch, pilot, fly)
    assert (received, accepted) == (N_PILOT, N_PILOT), f"pilot: {accepted} of {N_PILOT} applied"
    assert watch.seen(ids) > 0  # and they showed in the states (states DROP under load: not every one)


def test_pilot_controls_and_announces_itself(secure):
    handle, _, pilot, watch = secure
    assert pilot.pause()["status"] == P.STATUS_PAUSED
    try:
        t0 = watch.states.wait_for(lambda s: s["status"] == P.STATUS_PAUSED)["t"]
        state = pilot.step(10)
        assert state["t"] == pytest.approx(t0 + 10 * 1e-3)
    finally:
        assert pilot.resume()["status"] == P.STATUS_RUNNING
    token = pilot.session.liveliness().declare_token(handle.keys.pilot("station1"))  # allowed: no error
    token.undeclare()


def test_pilot_commands_through_a_declared_publisher_and_put(secure):
    """A plain zenoh client with the pilot's credentials: a publisher (z_pub's way), then session.put."""
    handle, cfg, pilot, watch = secure
    session = raw_session(handle.endpoint, "client", *creds(cfg, "pilot"))
    try:
        ids, matched = fresh_ids(), []
        published = count_commands(watch, pilot, lambda: matched.append(publish_commands(session, handle.keys.cmd, ids)))
        later = fresh_ids()
        put = count_commands(watch, pilot, lambda: put_commands(session, handle.keys.cmd, later))
    finally:
        session.close()
    assert matched == [True], "the pilot's publisher never saw the server's subscriber"
    assert published == (N_ATTACK, N_ATTACK), f"publisher: {published[1]} of {N_ATTACK} applied"
    assert put == (N_ATTACK, N_ATTACK), f"put after the publisher: {put[1]} of {N_ATTACK} applied"


def fresh_ids(n: int = N_ATTACK) -> list[int]:
    """Increasing ids above every earlier command's (so the server applies them, not drops them as stale)."""
    base = time.time_ns() // 1000
    return list(range(base, base + n))


# ---------------------------------------------------------------- observers
def test_observer_watches_and_discovers(secure):
    handle, cfg, pilot, _ = secure
    with handle.client(zenoh_config=str(cfg / "observer.json5")) as obs:
        assert obs.info()["name"] == NAME
        assert obs.subscribe_state().get(5.0)["v"] == P.PROTOCOL_VERSION
        assert "cmds_accepted" in obs.subscribe_diag().get(5.0)
        events = obs.subscribe_events()
        pilot.pause(), pilot.resume()  # produce events for the observer
        assert events.wait_for(lambda e: e["kind"] == P.EVENT_RESUMED, timeout_s=5.0)
    from flexflight.clients.client import Client

    with Client(connect=[handle.endpoint], prefix=handle.prefix, zenoh_config=str(cfg / "observer.json5"), timeout_s=5.0) as found:
        assert found.keys.name == NAME  # discovery through {prefix}/*/alive


def test_observer_commands_and_controls_apply_nothing(secure):
    handle, cfg, pilot, watch = secure
    ids = attack_ids()
    with handle.client(zenoh_config=str(cfg / "observer.json5")) as obs:
        received, accepted = count_commands(watch, pilot, lambda: [obs.send_command(throttle=0.55, cmd_id=i) for i in ids])
        for control in P.CONTROLS:
            with pytest.raises(ControlError, match="no reply"):
                obs.control(control, timeout_s=1.0)
    assert (received, accepted) == (0, 0), f"observer: {accepted} of {N_ATTACK} applied"
    assert watch.seen(ids) == 0
    assert watch.states.get(5.0)["status"] == P.STATUS_RUNNING  # pause/step/reset never reached the server


def test_observer_publisher_applies_nothing(secure):
    """The observer's credentials with z_pub's declared publisher: no match, nothing applied."""
    handle, cfg, pilot, watch = secure
    ids = attack_ids()
    received, accepted = commands_from_session(watch, pilot, handle, ("client", *creds(cfg, "observer")), ids, how="publisher")
    assert (received, accepted) == (0, 0), f"observer publisher: {accepted} of {N_ATTACK} applied"
    assert watch.seen(ids) == 0


# ---------------------------------------------------------------- strangers
@pytest.mark.parametrize("how", ["put", "publisher"])
def test_anonymous_peers_apply_nothing(secure, how):
    handle, _, pilot, watch = secure
    with pytest.raises(zenoh.ZError):
        raw_session(handle.endpoint, mode="client").close()  # a client session is refused outright
    ids = attack_ids()
    received, accepted = commands_from_session(watch, pilot, handle, ("peer",), ids, how=how)  # a peer opens, but alone
    assert (received, accepted) == (0, 0), f"anonymous peer: {accepted} of {N_ATTACK} applied"
    assert watch.seen(ids) == 0


@pytest.mark.parametrize("how", ["put", "publisher"])
def test_wrong_password_applies_nothing(secure, how):
    handle, cfg, pilot, watch = secure
    user, password = creds(cfg, "pilot")
    wrong = password[:-1] + ("A" if password[-1] != "A" else "B")
    with pytest.raises(zenoh.ZError):
        raw_session(handle.endpoint, "client", user, wrong).close()
    with pytest.raises(zenoh.ZError):
        raw_session(handle.endpoint, "client", "intruder", password).close()  # the right password, unknown user
    ids = attack_ids()
    received, accepted = commands_from_session(watch, pilot, handle, ("peer", user, wrong), ids, how=how)
    assert (received, accepted) == (0, 0), f"wrong password: {accepted} of {N_ATTACK} applied"
    assert watch.seen(ids) == 0


# ---------------------------------------------------------------- the pilot, out of bounds
def test_pilot_non_command_keys_reach_nobody(secure):
    handle, cfg, pilot, watch = secure
    k = handle.keys
    targets = [k.state, k.diag, k.event, k.info, k.ctl(P.CONTROL_PAUSE), f"{k.cmd}/x", f"{k.base}/other"]
    forged = []
    with handle.client(zenoh_config=str(cfg / "observer.json5")) as obs:
        for key in (k.state, k.diag, k.event):
            obs.subscribe(key, callback=lambda m: forged.append(m) if m.get("forged") else None)
        time.sleep(0.3)

        def attack():
            for i in range(N_ATTACK):
                pilot.session.put(targets[i % len(targets)], json.dumps({"forged": True, "id": i, "throttle": 0.55}))
            pilot.session.delete(k.cmd)  # a delete would reach the cmd subscriber as an empty sample

        received, accepted = count_commands(watch, pilot, attack)
    assert (received, accepted) == (0, 0), f"pilot off-key: {received} of {N_ATTACK + 1} received"
    assert forged == [], f"{len(forged)} forged messages reached an observer"


def test_pilot_wildcards_apply_nothing(secure):
    handle, _, pilot, watch = secure
    k = handle.keys
    wildcards = [f"{k.base}/*", f"{k.base}/**", f"{k.prefix}/*/cmd", f"{k.prefix}/**", "**"]
    ids = attack_ids()

    def attack():
        for i, cmd_id in enumerate(ids):
            pilot.session.put(wildcards[i % len(wildcards)], P.command_payload({P.THROTTLE: 0.55}, cmd_id))
            time.sleep(0.002)

    received, accepted = count_commands(watch, pilot, attack)
    assert (received, accepted) == (0, 0), f"pilot wildcard: {accepted} of {N_ATTACK} applied"
    assert watch.seen(ids) == 0
    assert watch.forged == 0
    for selector in (f"{k.base}/ctl/*", f"{k.base}/ctl/**", f"{k.base}/**"):
        assert [r for r in pilot.session.get(selector, timeout=1.0)] == [], selector


# ---------------------------------------------------------------- the measurement can fail
def test_same_attacks_land_without_secure(server_process, tmp_path):
    """Control: on a plain server the anonymous peer and the wildcard puts all arrive."""
    handle = server_process(name=NAME)
    with handle.client() as pilot, handle.client() as obs_client:

        class PlainWatch(Watch):
            def __init__(self):
                self.client = obs_client
                self.cmd_ids, self.forged, self._lock = set(), 0, threading.Lock()
                self.states = obs_client.subscribe_state()
                obs_client.subscribe_state(callback=self._note)
                self.diag = obs_client.subscribe_diag()

        watch = PlainWatch()
        watch.states.get(5.0)
        ids = attack_ids()
        # a peer needs a moment to learn the server's subscriber
        anonymous = commands_from_session(watch, pilot, handle, ("peer",), ids, settle_s=0.5)
        published = commands_from_session(watch, pilot, handle, ("peer",), attack_ids(), settle_s=0.5, how="publisher")
        wild = attack_ids()
        wildcard = count_commands(watch, pilot, lambda: put_commands(pilot.session, f"{handle.keys.base}/*", wild))
    assert anonymous == (N_ATTACK, N_ATTACK)
    assert published == (N_ATTACK, N_ATTACK)
    assert wildcard[0] == N_ATTACK  # all received (ids are older than the pilot's: stale, not applied)
    assert watch.forged == N_ATTACK  # and P/* also put them on P/state: forged states for every observer


# ---------------------------------------------------------------- mutual TLS
def test_mutual_tls(tmp_path):
    cfg = tmp_path / "cfg"
    handle = start_secure(tmp_path, cfg, tls=True)
    try:
        with handle.client(zenoh_config=str(cfg / "pilot.json5")) as pilot:
            watch = Watch(handle, cfg / "observer.json5")
            try:
                watch.states.get(5.0)
                n = 20
                ok = count_commands(watch, pilot, lambda: [pilot.send_command(throttle=0.5) or time.sleep(PILOT_PERIOD_S) for _ in range(n)])
                assert ok == (n, n)
                # The pilot's password with the observer's certificate: neither subject matches.
                user, password = creds(cfg, "pilot")
                mixed_tls = {
                    "root_ca_certificate": str(cfg / "ca.pem"),
                    "connect_certificate": str(cfg / "observer.pem"),
                    "connect_private_key": str(cfg / "observer-key.pem"),
                    "enable_mtls": True,
                }
                ids = attack_ids()
                mixed = raw_session(handle.endpoint, "client", user, password, tls=mixed_tls)
                try:
                    assert count_commands(watch, pilot, lambda: put_commands(mixed, handle.keys.cmd, ids)) == (0, 0)
                finally:
                    mixed.close()
                with pytest.raises(zenoh.ZError):  # no client certificate: the TLS handshake fails
                    raw_session(handle.endpoint, "client", user, password, tls={"root_ca_certificate": str(cfg / "ca.pem")}).close()
                with pytest.raises(zenoh.ZError):  # plain TCP to a TLS port
                    raw_session(handle.endpoint.replace("tls/", "tcp/"), "client", user, password).close()
            finally:
                watch.close()
    finally:
        handle.stop()


# ---------------------------------------------------------------- the ACL alone
def test_only_the_pilot_may_announce_a_pilot(tmp_path):
    """P/pilot/<id> liveliness tokens (lost-pilot fallback): the pilot's pass, an observer's do not.

    The server does not watch pilot tokens yet, so a bare peer with the
    generated server configuration stands in for it (same ACL, real TCP).
    """
    keys = P.Keys(f"ffsec-{uuid.uuid4().hex[:8]}", NAME)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    G.generate(tmp_path, keys, [endpoint])
    server = zenoh.open(zenoh.Config.from_json5(json.dumps(load_json5(tmp_path / "server.json5"))))
    seen: list[str] = []
    try:
        server.liveliness().declare_subscriber(
            keys.pilot_any, lambda s: seen.append(str(s.key_expr)) if s.kind == zenoh.SampleKind.PUT else None
        )
        for role in ("observer", "pilot"):
            user, password = creds(tmp_path, role)
            client = raw_session(endpoint, "client", user, password)
            try:
                client.liveliness().declare_token(keys.pilot(role))
                deadline = time.monotonic() + 2.0
                while time.monotonic() < deadline and keys.pilot(role) not in seen:
                    time.sleep(0.05)
            finally:
                client.close()
    finally:
        server.close()
    assert seen.count(keys.pilot("pilot")) == 1
    assert keys.pilot("observer") not in seen


# ---------------------------------------------------------------- refusing to start
def _serve(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    argv = [sys.executable, "-m", "flexflight.server.cli", "serve", "--listen", f"tcp/127.0.0.1:{free_port()}", *args]
    return subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=timeout_s, stdin=subprocess.DEVNULL, check=False)


def test_serve_secure_refuses_unsafe_configs(tmp_path):
    G.generate(tmp_path / "good", P.Keys(), [P.DEFAULT_ENDPOINT])
    good = load_json5(tmp_path / "good" / "server.json5")
    allow = json.loads(json.dumps(good))
    allow["access_control"]["default_permission"] = "allow"
    (tmp_path / "allow.json5").write_text(json.dumps(allow))
    (tmp_path / "plain.json5").write_text('{ mode: "peer" }')
    cases = [
        ((), "--secure needs --zenoh-config"),
        (("--zenoh-config", str(tmp_path / "plain.json5")), "authentication is not enabled"),
        (("--zenoh-config", str(tmp_path / "plain.json5")), "access control is not enabled"),
        (("--zenoh-config", str(tmp_path / "allow.json5")), "does not deny by default"),
        (("--zenoh-config", str(REPO / "examples" / "secure" / "server.json5")), "example credentials"),
    ]
    for args, message in cases:
        proc = _serve("--secure", *args)
        assert proc.returncode == 2, (args, proc.stderr)
        lines = [line for line in proc.stderr.splitlines() if line.startswith("flexflight serve:")]
        assert len(lines) == 1 and message in lines[0], (args, proc.stderr)
        assert "ready" not in proc.stderr
