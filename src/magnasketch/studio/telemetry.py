"""Live telemetry of a flight from its ``log.csv`` as the ``fly`` command writes it (one row per
controller tick, line-buffered): the drone's estimate on the board, height, battery, phase, how
fast rows arrive, and the ink so far as the estimate shows it (its x, y while drawing with the
stylus down: at most :data:`~magnasketch.flight.safety.PEN_DOWN_Z_M` above the board)."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

from magnasketch.flight.safety import PEN_DOWN_Z_M
from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES

_COL = {name: i for i, name in enumerate(FLIGHTLOG_HEADER)}
INK_STEP_M = 0.0005
"""Ink points closer than this to the last one sent are not sent again (m)."""


class LogTail:
    """Reads the rows appended to a flight log since the last :meth:`poll`."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._pos = 0
        self._partial = b""
        self._header = True
        self._last_ink: tuple[float, float] | None = None
        self._times: list[float] = []
        self.rows = 0

    def poll(self) -> dict[str, Any] | None:
        """The newest row as a telemetry sample (board frame, m; V; s), with ``ink_mm``: the new
        drawing points in board mm (None where the stylus lifted), and ``rows_per_s`` over the last second of wall time; None if
        nothing new arrived."""
        try:
            with self.path.open("rb") as f:
                f.seek(self._pos)
                chunk = f.read()
        except OSError:
            return None
        if not chunk:
            return None
        self._pos += len(chunk)
        lines = (self._partial + chunk).split(b"\n")
        self._partial = lines.pop()
        if self._header and lines:
            lines.pop(0)
            self._header = False
        rows = [_parse(ln) for ln in lines if ln.strip()]
        rows = [r for r in rows if r is not None]
        if not rows:
            return None
        now = time.monotonic()
        self._times = [t for t in self._times if now - t < 1.0] + [now] * len(rows)
        self.rows += len(rows)
        ink: list[list[float] | None] = []
        for r in rows:
            x, y, z = r[_COL["est_x"]], r[_COL["est_y"]], r[_COL["est_z"]]
            down = MODES[int(r[_COL["mode"]])] == "draw" and z <= PEN_DOWN_Z_M
            if not (down and math.isfinite(x) and math.isfinite(y)):
                if self._last_ink is not None:  # the stylus lifted: the line breaks here
                    ink.append(None)
                    self._last_ink = None
                continue
            last = self._last_ink
            if last is None or math.hypot(x - last[0], y - last[1]) >= INK_STEP_M:
                self._last_ink = (x, y)
                ink.append([round(x * 1e3, 2), round(y * 1e3, 2)])
        r = rows[-1]
        return {
            "t_s": _f(r[_COL["t"]]),
            "mode": MODES[int(r[_COL["mode"]])],
            "pos_m": [_f(r[_COL[c]]) for c in ("est_x", "est_y", "est_z")],
            "sp_m": [_f(r[_COL[c]]) for c in ("sp_x", "sp_y", "sp_z")],
            "vbat_V": _f(r[_COL["vbat"]]),
            "rows_per_s": len(self._times),
            "rows": self.rows,
            "ink_mm": ink,
        }


def _parse(line: bytes) -> list[float] | None:
    parts = line.decode("utf-8", "replace").split(",")
    if len(parts) != len(FLIGHTLOG_HEADER):
        return None
    try:
        vals = [float(p) if p else math.nan for p in parts]
    except ValueError:
        return None
    mode = vals[_COL["mode"]]
    return vals if math.isfinite(mode) and 0 <= mode < len(MODES) else None


def _f(v: float) -> float | None:
    return round(v, 5) if math.isfinite(v) else None
