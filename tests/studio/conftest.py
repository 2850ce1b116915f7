"""Fixtures for the studio tests: quick settings, the studio and a sim-server as the user starts
them (subprocesses of ``magnasketch``), and one headless chromium."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from results.conftest import chromium_exe  # noqa: F401 - the shared chromium fixture

FAST_TOML = """\
# quick drawings for the tests: the paper's cached hover MPC, three learning flights
[mpc]
linearization = "hover"
horizon = 10

[flight]
compensation_iterations = 3
"""
DOCS = Path(__file__).resolve().parents[2] / "docs" / "studio"


@pytest.fixture(scope="session")
def fast_toml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A --config file that keeps drawings quick."""
    p = tmp_path_factory.mktemp("cfg") / "fast.toml"
    p.write_text(FAST_TOML)
    return p


def magnasketch(*args: str, **kw: object) -> subprocess.Popen[str]:
    """``magnasketch ARGS`` as a user runs it, with this checkout's source first."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.Popen([sys.executable, "-m", "magnasketch", *args], env=env, text=True,
                            **kw)  # type: ignore[call-overload]  # fmt: skip


@dataclass
class Running:
    """A started server: its process, base URL, token (studio) and stderr file."""

    proc: subprocess.Popen[str]
    base: str
    token: str
    log: Path
    work: Path

    def log_text(self) -> str:
        return self.log.read_text(errors="replace")


def _stop(proc: subprocess.Popen[str], timeout_s: float = 60) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory, fast_toml: Path) -> Iterator[Running]:
    """``magnasketch studio --port 0`` with the quick settings; stopped (Ctrl-C) at the end."""
    tmp = tmp_path_factory.mktemp("studio")
    log = tmp / "studio.log"
    with log.open("w") as err:
        proc = magnasketch("studio", "--port", "0", "--work", str(tmp / "work"), "-c",
                           str(fast_toml), stdout=subprocess.PIPE, stderr=err)  # fmt: skip
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        m = re.search(r"(http://[\d.:]+)/\?token=(\S+)", first)
        assert m, f"no URL printed: {first!r} {log.read_text()}"
        base, token = m[1], m[2]
        _wait_http(base)
        yield Running(proc, base, token, log, tmp / "work")
    finally:
        _stop(proc)


def _wait_http(base: str, timeout_s: float = 30) -> None:
    import urllib.error
    import urllib.request

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            urllib.request.urlopen(base + "/static/style.css", timeout=2).close()
            return
        except (urllib.error.URLError, OSError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def free_udp_port() -> int:
    """A UDP port nobody listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def sim_server(tmp_path_factory: pytest.TempPathFactory, fast_toml: Path) -> Iterator[Running]:
    """``magnasketch sim-server`` recording its flights; ``base`` is its URI."""
    tmp = tmp_path_factory.mktemp("simserver")
    port = free_udp_port()
    log = tmp / "sim-server.log"
    with log.open("w") as err:
        proc = magnasketch("sim-server", "--port", str(port), "-o", str(tmp / "flights"), "-c",
                           str(fast_toml), stderr=err)  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while "listening" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.1)
        yield Running(proc, f"udp://127.0.0.1:{port}", "", log, tmp / "flights")
    finally:
        _stop(proc)
