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
