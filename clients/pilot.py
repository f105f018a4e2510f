"""`flexflight pilot`: a joystick (or the keyboard) flies the server's airplane.

    flexflight pilot                                   # first joystick, else keyboard
    flexflight pilot --elevator-axis 1 --throttle-axis 3 --expo 0.4 --deadband 0.08
    flexflight pilot --mapping my_stick.yaml           # see clients/pilot_mapping.py
    SDL_VIDEODRIVER=dummy flexflight pilot --inject 1=0.2 --duration 5 --screenshot pilot.png

Sends a command at 50 Hz with increasing ids, holds the liveliness token
P/pilot/<id> while running (the server falls back to trim when it goes),
and shows pitch, airspeed, altitude, alpha, cockpit q, the controls, the
status and the link health in a small window.

Keyboard: Down/S pulls (nose up), Up/W pushes, spring-centred; PageUp/PageDown (or
+/-) throttle; T takes the current elevator as the hands-off trim; P pauses
or resumes the server; R resets it; Esc or Q quits.
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import re
import socket
import threading
import time

from flexflight.clients import pilot_mapping as PM
from flexflight.clients.connection import add_connection_arguments
from flexflight.server.cliopts import quantity

DEG = 180.0 / math.pi
TAKE_FRACTION = 0.15  # stick travel (of the mapping's full authority) that takes command authority


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_connection_arguments(parser)
    g = parser.add_argument_group("inputs")
    g.add_argument("--mapping", metavar="FILE.yaml", help="axis mapping file (flags below override it)")
    g.add_argument("--joystick", type=int, default=0, metavar="N", help="joystick index (default 0)")
    g.add_argument("--keyboard", action="store_true", help="ignore joysticks, fly with the keyboard")
    g.add_argument("--elevator-axis", type=int, metavar="N", help="pitch axis number (default 1)")
    g.add_argument("--throttle-axis", type=int, metavar="N", help="throttle axis number (default 2; -1: none)")
    g.add_argument("--invert-elevator", action=argparse.BooleanOptionalAction, default=None)
    g.add_argument("--invert-throttle", action=argparse.BooleanOptionalAction, default=None)
    g.add_argument("--deadband", type=float, help="pitch deadband, fraction of travel (default 0.05)")
    g.add_argument("--expo", type=float, help="pitch expo in [0, 1] (default 0.3)")
    g.add_argument("--authority", metavar="ANGLE", help="elevator travel for full stick from trim (default '10 deg')")
    g.add_argument("--inject", metavar="AXIS=VALUE,...",
                   help="fixed axis values instead of a device (demos, tests), e.g. 1=0.2,2=-1")
    s = parser.add_argument_group("station")
    s.add_argument("--rate", type=float, default=50.0, metavar="HZ", help="command rate (default 50)")
    s.add_argument("--id", dest="pilot_id", help="pilot id for the liveliness token (default host-pid)")
    s.add_argument("--lease-ms", type=int, default=1000, metavar="MS",
                   help="zenoh lease this station announces: a hung station or a lost link puts the server in "
                        "fallback after at most this long (default %(default)s; zenoh's own is 10000; a "
                        "--zenoh-config lease wins)")
    s.add_argument("--duration", type=quantity("time", "s"), metavar="VALUE[s]", help="quit after this much time")
    s.add_argument("--headless", action="store_true", help="no window (same as SDL_VIDEODRIVER=dummy)")
    s.add_argument("--screenshot", metavar="PNG", help="save the window to PNG when quitting")


def mapping_from_args(args) -> PM.Mapping:
    m = PM.load(args.mapping) if args.mapping else PM.Mapping()
    el = {k: v for k, v in (("axis", args.elevator_axis), ("invert", args.invert_elevator),
                            ("deadband", args.deadband), ("expo", args.expo), ("authority", args.authority))
          if v is not None}
    th = {k: v for k, v in (("axis", args.throttle_axis), ("invert", args.invert_throttle)) if v is not None}
    if th.get("axis") == -1:
        th["axis"] = 10**6  # no such axis: the throttle then stays on the keyboard
    return PM.parse({**({"elevator": el} if el else {}), **({"throttle": th} if th else {})}, m, "flags")


def parse_inject(text: str | None) -> list[float] | None:
    if not text:
        return None
    axes: dict[int, float] = {}
    for part in text.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*=\s*([-+0-9.eE]+)\s*", part)
        if not m:
            raise PM.MappingError(f"--inject: expected AXIS=VALUE pairs like 1=0.2, got {part!r}")
        axes[int(m.group(1))] = float(m.group(2))
    return [axes.get(i, 0.0) for i in range(max(axes) + 1)]


def default_pilot_id() -> str:
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", f"{socket.gethostname()}-{os.getpid()}")


class LinkHealth:
    """State age and rate, command echo latency."""

    def __init__(self):
        self.arrivals: collections.deque = collections.deque(maxlen=2000)
        self.sent: dict[int, float] = {}
        self._lock = threading.Lock()  # `sent` is touched by zenoh's thread and the station's
        self.echo_ms: float | None = None
        self.last_state_wall: float | None = None

    def on_state(self, state: dict) -> None:  # zenoh's thread
        now = time.monotonic()
        self.arrivals.append(now)
        self.last_state_wall = now
        if state.get("cmd_id") is None:
            return
        with self._lock:
            sent = self.sent.pop(state["cmd_id"], None)
            if sent is not None:
                self.echo_ms = 1e3 * (now - sent)
                for k in [k for k in self.sent if k < state["cmd_id"]]:
                    del self.sent[k]

    def on_sent(self, cmd_id: int) -> None:  # the station's thread
        with self._lock:
            self.sent[cmd_id] = time.monotonic()
            if len(self.sent) > 500:
                self.sent.pop(next(iter(self.sent)))

    def state_rate_hz(self) -> float:
        now = time.monotonic()
        arrivals = tuple(self.arrivals)  # one atomic copy: zenoh's thread appends meanwhile
        return float(sum(1 for t in arrivals if now - t <= 1.0))

    def age_ms(self) -> float | None:
        return None if self.last_state_wall is None else 1e3 * (time.monotonic() - self.last_state_wall)


class PilotStation:
    """One pilot: inputs -> commands at a fixed rate, plus the status window."""

    def __init__(self, client, mapping: PM.Mapping, *, pilot_id: str, rate_hz: float = 50.0,
                 joystick_index: int = 0, keyboard_only: bool = False, inject: list[float] | None = None):
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        self.pg = pygame
        self.client = client
        self.mapping = mapping
        self.period = 1.0 / rate_hz
        self.inject = inject
        self.health = LinkHealth()
        self.latest: dict | None = None
        self.commands_sent = 0
        self.last_cmd: dict[str, float] = {}
        self.quit = False
        self.message = ""
        pygame.display.init()
        pygame.font.init()
        pygame.joystick.init()
        self.screen = pygame.display.set_mode((560, 360))
        pygame.display.set_caption(f"flexflight pilot - {client.keys.base}")
        self.font = pygame.font.Font(None, 24)
        self.joystick = None
        if inject is None and not keyboard_only and pygame.joystick.get_count() > joystick_index:
            self.joystick = pygame.joystick.Joystick(joystick_index)
        self.source = ("injected axes" if inject is not None else
                       f"joystick {self.joystick.get_name()}" if self.joystick else "keyboard")
        self.kb_pitch = PM.KeyboardPitch(mapping.keyboard_pitch_rate)
        info = client.info()
        el = next((c for c in info.get("controls", []) if c.get("wire") == "elevator_rad"), {})
        self.elevator_limits = (float(el.get("min", -math.pi)), float(el.get("max", math.pi)))
        self.states = client.subscribe_state(callback=self._on_state)
        first = self.states.wait_latest(client.timeout_s)
        self.latest = first
        self.trim_elevator = float(first["controls"]["elevator_rad"])  # hands-off = the trim we found
        self.throttle = float(first["controls"]["throttle"])
        self.pilot_id = pilot_id
        # Command authority (servers that have it): commands carry our id; the stick past TAKE_FRACTION of its
        # travel takes authority when nobody above a pilot station holds it.
        self.authority_supported = "authority" in info
        self.token = None
        if self.authority_supported:
            client.become_commander(pilot_id, token_key=client.keys.pilot(pilot_id))  # holds P/pilot/<id>
        else:
            self.token = client.session.liveliness().declare_token(client.keys.pilot(pilot_id))
        self._last_take = -math.inf
        self._shown_holder: dict | None = None
        self.authority_note = ""

    def _on_state(self, state: dict) -> None:  # zenoh thread: keep it short
        self.latest = state
        self.health.on_state(state)

    # -------------------------------------------------------- inputs
    def _events(self) -> tuple[bool, bool]:
        pg = self.pg
        for ev in pg.event.get():
            if ev.type == pg.QUIT:
                self.quit = True
            elif ev.type == pg.KEYDOWN:
                self._key(ev.key)
        keys = pg.key.get_pressed()
        up = keys[pg.K_DOWN] or keys[pg.K_s]  # pull (stick back) = nose up, as in most simulators
        down = keys[pg.K_UP] or keys[pg.K_w]  # push = nose down
        return bool(up), bool(down)

    def _key(self, key) -> None:
        pg, c = self.pg, self.client
        step = self.mapping.keyboard_throttle_step
        try:
            if key in (pg.K_ESCAPE, pg.K_q):
                self.quit = True
            elif key in (pg.K_PAGEUP, pg.K_EQUALS, pg.K_PLUS, pg.K_KP_PLUS):
                self.throttle = PM.clamp(self.throttle + step, 0.0, 1.0)
            elif key in (pg.K_PAGEDOWN, pg.K_MINUS, pg.K_KP_MINUS):
                self.throttle = PM.clamp(self.throttle - step, 0.0, 1.0)
            elif key == pg.K_t and self.latest:
                self.trim_elevator = float(self.latest["controls"]["elevator_rad"])
                self.message = f"trim elevator {self.trim_elevator * DEG:.2f} deg"
            elif key == pg.K_p:
                paused = self.latest and self.latest["status"] == "paused"
                self.message = f"server {(c.resume() if paused else c.pause())['status']}"
            elif key == pg.K_r:
                self.message = f"server reset: {c.reset()['status']}"
        except Exception as e:  # noqa: BLE001 - a failed control is shown, not fatal
            self.message = str(e)[:80]

    def command(self, dt: float) -> dict[str, float]:
        """This tick's command from the active input."""
        up, down = self._events()
        if self.inject is not None or self.joystick is not None:
            axes = self.inject if self.inject is not None else [
                self.joystick.get_axis(i) for i in range(self.joystick.get_numaxes())]
            cmd = self.mapping.from_axes(axes, self.trim_elevator, self.elevator_limits)
            cmd.setdefault("throttle", self.throttle)  # no throttle axis: keyboard throttle
            return cmd
        pitch = self.kb_pitch.update(up, down, dt)
        return {"elevator_rad": self.mapping.elevator_rad(pitch, self.trim_elevator, self.elevator_limits),
                "throttle": self.throttle}

    # -------------------------------------------------------- loop
    def holder(self) -> dict | None:
        return (self.latest or {}).get("authority")

    def _maybe_take(self, cmd: dict[str, float]) -> None:
        """Stick moved past the threshold and nobody holds authority: take it (at most once a second)."""
        if not self.authority_supported:
            return
        moved = abs(cmd.get("elevator_rad", self.trim_elevator) - self.trim_elevator)
        holder = self.holder()
        if moved < TAKE_FRACTION * self.mapping.authority_rad or (holder and holder.get("src") == self.pilot_id):
            return
        now = time.monotonic()
        if now - self._last_take < 1.0:
            return
        self._last_take = now
        try:
            self.authority_note = self.client.authority("take", role="pilot", timeout_s=0.5).get("message", "")
        except Exception as e:  # noqa: BLE001 - refused (someone above holds it) or no reply: shown, not fatal
            self.authority_note = str(e)[:90]

    def authority_line(self) -> tuple[str, tuple[int, int, int]]:
        if not self.authority_supported:
            return "authority: not supported by this server", (230, 230, 230)
        h = self.holder()
        if h is None:
            return "authority: nobody holds it (commands applied; move the stick to take it)", (230, 230, 230)
        if h.get("src") == self.pilot_id:
            return "authority: YOU fly the airplane", (120, 220, 120)
        return (f"authority: {h.get('role')} {h.get('src')} flies - your commands are NOT applied", (255, 80, 80))

    def tick(self, dt: float) -> None:
        cmd = self.command(dt)
        self._maybe_take(cmd)
        holder = self.holder()
        if self.authority_supported and holder != self._shown_holder:  # the console says it too
            self._shown_holder = holder
            print(f"flexflight pilot: {self.authority_line()[0]}", flush=True)
        cmd_id = self.client.send_command(**cmd)
        self.health.on_sent(cmd_id)
        self.commands_sent += 1
        self.last_cmd = cmd
        self.draw()

    def run(self, duration_s: float | None = None, stop=lambda: False) -> None:
        start = last = time.monotonic()
        next_t = start
        while not self.quit and not stop():
            now = time.monotonic()
            if duration_s is not None and now - start >= duration_s:
                break
            self.tick(now - last)
            last = now
            next_t += self.period
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                next_t = time.monotonic()  # late: no burst of catch-up commands

    def lines(self) -> list[tuple[str, tuple[int, int, int]]]:
        s = self.latest or {}
        white, amber, red, green = (230, 230, 230), (255, 190, 0), (255, 80, 80), (120, 220, 120)
        status = s.get("status", "-")
        age = self.health.age_ms()
        link_ok = age is not None and age < 200
        c = s.get("controls", {})
        out = [
            (f"{self.client.keys.base}   input: {self.source}", white),
            (f"status: {status}   t = {s.get('t', 0):.2f} s", green if status == "running" else amber),
            (f"pitch  theta {s.get('euler_rad', [0, 0, 0])[1] * DEG:7.2f} deg    alpha {s.get('alpha_rad', 0) * DEG:6.2f} deg",
             white),
            (f"airspeed {s.get('airspeed_mps', 0):7.1f} m/s    altitude {s.get('altitude_m', 0):8.1f} m", white),
            (f"cockpit q {s.get('sensors', {}).get('q_cockpit_radps', 0) * DEG:7.2f} deg/s   "
             f"nz {s.get('sensors', {}).get('nz_g', 0):5.2f} g", white),
            (f"elevator cmd {self.last_cmd.get('elevator_rad', 0) * DEG:6.2f}  actual {c.get('elevator_rad', 0) * DEG:6.2f} deg"
             f"  (trim {self.trim_elevator * DEG:.2f})", white),
            (f"throttle cmd {self.last_cmd.get('throttle', 0):5.3f}  actual {c.get('throttle', 0):5.3f}", white),
            (f"link: state age {age if age is not None else float('nan'):6.0f} ms, "
             f"{self.health.state_rate_hz():5.0f} states/s, echo "
             f"{self.health.echo_ms if self.health.echo_ms is not None else float('nan'):5.1f} ms", green if link_ok else red),
            (f"commands sent {self.commands_sent} (last id {self.client.last_cmd_id})   pilot {self.pilot_id}", white),
            self.authority_line(),
            (self.message or self.authority_note, amber),
        ]
        return out

    def draw(self) -> None:
        self.screen.fill((20, 24, 30))
        for i, (text, color) in enumerate(self.lines()):
            self.screen.blit(self.font.render(text, True, color), (12, 10 + 31 * i))
        self.pg.display.flip()

    def screenshot(self, path: str) -> None:
        self.draw()
        self.pg.image.save(self.screen, path)

    def close(self) -> None:
        try:
            if self.token is not None:
                self.token.undeclare()
            if self.authority_supported:
                self.client.drop_commander()  # our P/pilot/<id> token: the station is gone
        except Exception:  # noqa: BLE001 - session may already be closing
            pass
        self.states.close()
        self.pg.quit()


def run(args) -> int:
    if args.headless:
        os.environ["SDL_VIDEODRIVER"] = "dummy"
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    from flexflight.clients.runner import UsageError, output_path, run_client

    plan = {}

    def before() -> None:
        try:
            plan["mapping"], plan["inject"] = mapping_from_args(args), parse_inject(args.inject)
        except PM.MappingError as e:
            raise UsageError(e) from None
        if args.screenshot:
            output_path(args.screenshot, "screenshot")

    def body(client, stop) -> int:
        station = PilotStation(client, plan["mapping"], pilot_id=args.pilot_id or default_pilot_id(), rate_hz=args.rate,
                               joystick_index=args.joystick, keyboard_only=args.keyboard, inject=plan["inject"])
        try:
            print(f"flexflight pilot: flying {client.keys.base} with {station.source}, {args.rate:g} Hz commands, "
                  f"token {client.keys.pilot(station.pilot_id)}", flush=True)
            station.run(args.duration, stop=lambda: bool(stop))
            if args.screenshot:
                station.screenshot(args.screenshot)
            why = stop.reason or ("quit" if station.quit else "duration")
            print(f"flexflight pilot: stopped ({why}), {station.commands_sent} commands sent, last echo "
                  f"{station.health.echo_ms if station.health.echo_ms is not None else float('nan'):.1f} ms", flush=True)
            return 0
        finally:
            station.close()

    return run_client("pilot", args, body, before=before)
