"""Live telemetry read from a flight log while it is written."""

from __future__ import annotations

import math
from pathlib import Path

from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES, FlightLogWriter
from magnasketch.studio.telemetry import LogTail


def row(t: float, mode: str, x: float, y: float, z: float, vbat: float = 3.9) -> list[float]:
    r = [math.nan] * len(FLIGHTLOG_HEADER)
    for k, v in {"t": t, "mode": MODES.index(mode), "est_x": x, "est_y": y, "est_z": z,
                 "vbat": vbat}.items():  # fmt: skip
        r[FLIGHTLOG_HEADER.index(k)] = v
    return r


def test_tail_gives_the_newest_row_and_ink_only_with_the_stylus_down(tmp_path: Path) -> None:
    w = FlightLogWriter(tmp_path / "log.csv")
    tail = LogTail(tmp_path / "log.csv")
    assert tail.poll() is None  # header only
    w.write(row(0.0, "takeoff", 0.0, 0.0, 0.1))
    s = tail.poll()
    assert s is not None and s["mode"] == "takeoff" and s["pos_m"] == [0.0, 0.0, 0.1]
    assert s["ink_mm"] == [] and s["vbat_V"] == 3.9
    for i in range(10):  # drawing 1 mm steps, stylus down
        w.write(row(1 + i * 0.01, "draw", 0.001 * i, 0.0, -0.001))
    w.write(row(1.2, "draw", 0.02, 0.0, 0.01))  # a pen-up move inside the draw phase
    w.write(row(1.3, "draw", 0.03, 0.0, -0.001))
    s = tail.poll()
    assert s is not None and s["rows"] == 13 and s["pos_m"][0] == 0.03
    ink = s["ink_mm"]
    assert ink[:2] == [[0.0, 0.0], [1.0, 0.0]] and len(ink) == 12
    assert ink[10] is None and ink[11] == [30.0, 0.0]  # the line breaks where the stylus lifted
    assert tail.poll() is None  # nothing new
    w.close()
