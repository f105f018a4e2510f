"""`flexflight serve` refuses bad set-ups with a clear message and exit status 2."""

import argparse
import socket

import pytest

from server import serve_cmd


def run_serve(*argv: str) -> int:
    parser = argparse.ArgumentParser()
    serve_cmd.add_arguments(parser)
    return serve_cmd.run(parser.parse_args(list(argv)))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--rate", "0"], "--rate"),
        (["--speed", "-1"], "--speed"),
        (["--publish-every", "0"], "--publish-every"),
        (["--rt-priority", "200"], "--rt-priority"),
        (["--max-catchup-ms", "0.1", "--rate", "1000"], "--max-catchup-ms"),
        (["--vehicle", "/nonexistent/plane.yaml"], "cannot load vehicle"),
        (["--listen", "nonsense"], "bad zenoh setting"),
        (["--name", "a/b"], "name"),
        (["--prefix", "flex*"], "prefix"),
        (["--mach", "9.0"], "cannot start the simulation"),
    ],
)
def test_bad_setups_exit_2(argv, message, capsys):
    assert run_serve(*argv) == 2
    assert message in capsys.readouterr().err


def test_port_in_use_exits_2(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert run_serve("--listen", f"tcp/127.0.0.1:{port}") == 2
    assert "cannot open zenoh session" in capsys.readouterr().err
