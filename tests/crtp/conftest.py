"""Fixtures: a virtual Crazyflie server on a free 127.0.0.1 port, stopped after the test."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "flight"))


@pytest.fixture
def serve():  # noqa: ANN201
    """``serve(vehicle, **kw)`` -> a started VirtualCrazyflieServer (stopped at teardown)."""
    from magnasketch.crtp.server import VirtualCrazyflieServer

    started = []

    def make(vehicle, **kw):  # noqa: ANN001, ANN202
        srv = VirtualCrazyflieServer(vehicle, port=0, **kw).start()
        started.append(srv)
        return srv

    yield make
    for s in started:
        if s._running.is_set():
            s.stop()
