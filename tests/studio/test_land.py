"""LAND's signal: once per flight, to the flight's own process, never after it has landed."""

from __future__ import annotations

import subprocess
import sys

import pytest

from magnasketch.errors import UserError
from magnasketch.studio.flightjob import Flight, check_uri
from magnasketch.studio.jobs import Events

CHILD = ("import signal, sys, time\n"
         "signal.signal(signal.SIGINT, lambda *a: (print('SIGINT', flush=True), sys.exit(7)))\n"
         "print('ready', flush=True)\n"
         "time.sleep(30)\n")  # fmt: skip


def _child() -> subprocess.Popen[bytes]:
    p = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE)
    assert p.stdout is not None and p.stdout.readline().strip() == b"ready"
    return p


def test_land_signals_once_and_not_after_landing() -> None:
    ev = Events()
    f = Flight(ev, None)
    assert f.land() == "nothing is flying"
    f._proc = _child()  # a stand-in for the `fly` process (the real one: tests/studio/test_e2e)
    try:
        f.mode = "landed"
        assert "has landed" in f.land() and f._proc.poll() is None  # parameters being put back
        f.mode = "draw"
        assert f.land().startswith("LAND sent")
        assert f._proc.wait(timeout=10) == 7 and f._proc.stdout.read().strip() == b"SIGINT"
        assert [e["kind"] for e in ev.since(0)] == ["land-sent"]
        assert f.land() == "nothing is flying"
    finally:
        f._proc.kill()
        f._proc.wait()


@pytest.mark.parametrize("bad", ["", "file:///etc/passwd", "udp://x; rm -rf /", "--help",
                                 "radio://0\n"])  # fmt: skip
def test_only_crazyflie_uris_reach_the_command_line(bad: str) -> None:
    assert check_uri("radio://0/80/2M/E7E7E7E7E7") == "radio://0/80/2M/E7E7E7E7E7"
    with pytest.raises(UserError, match="URI|drone"):
        check_uri(bad)


def test_children_get_ctrl_c_even_from_a_studio_that_ignores_it() -> None:
    """A studio started as a background job of a script has SIGINT ignored, which a child would
    inherit; the studio's children arm Ctrl-C first, so LAND still reaches them."""
    import signal
    import time

    from magnasketch.studio.flightjob import MAGNASKETCH

    from .conftest import free_udp_port

    p = subprocess.Popen([*MAGNASKETCH, "sim-server", "--port", str(free_udp_port()),
                          "--duration", "60"], stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))  # fmt: skip
    try:
        assert p.stderr is not None and "listening" in p.stderr.readline()
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        p.wait(timeout=20)
        assert time.monotonic() - t0 < 20 and "served" in p.stderr.read()
    finally:
        p.kill()
        p.wait()
