"""Board calibration step by step: the ``magnasketch calibrate-board`` command itself, run as a
child process whose prompts ("hold the drone level with the stylus on point k, then press Enter")
become the page's steps and whose Enter is the page's *Measured* button.

It writes the work folder's ``board.toml``; drawings previewed after it get its ``[flight]``
settings (:func:`magnasketch.studio.inputs.settings_toml`). The drone is carried by hand, nothing
flies: *Cancel* simply stops the command.
"""

from __future__ import annotations

import os
import subprocess
import threading
from pathlib import Path
from typing import Any

from magnasketch.errors import UserError
from magnasketch.studio.flightjob import MAGNASKETCH
from magnasketch.studio.jobs import Events

PROMPT = "then press Enter"
"""The end of calibrate-board's prompt for each point."""


def grid_points(preset: str | None, config: Path | None, grid: int) -> list[dict[str, Any]]:
    """The points calibrate-board asks for, in its order: board mm (centre origin, y up) and name."""
    from magnasketch.config import load_config, override
    from magnasketch.flight.calibrate import calibration_points

    cfg = override(load_config(preset, config), {"flight": {"board_grid": grid}}, "grid")
    pts, names = calibration_points(cfg)
    return [{"mm": [round(float(x) * 1e3, 1), round(float(y) * 1e3, 1)], "name": n}
            for (x, y), n in zip(pts, names, strict=True)]  # fmt: skip


class Calibration:
    """At most one calibrate-board run at a time."""

    def __init__(self, events: Events, out: Path, preset: str | None, config: Path | None) -> None:
        self.events, self.out, self.preset, self.config = events, out, preset, config
        self._proc: subprocess.Popen[bytes] | None = None
        self.step = 0

    @property
    def running(self) -> bool:
        """True while calibrate-board runs."""
        return self._proc is not None and self._proc.poll() is None

    def start(self, uri: str, grid: int) -> list[dict[str, Any]]:
        """Start calibrate-board on ``uri`` with a ``grid`` x ``grid`` grid; returns the points."""
        if self.running:
            raise UserError("a board calibration is already running: finish or cancel it")
        if grid not in (2, 3, 4, 5, 6):
            raise UserError("grid: 2 (corners, pose only) to 6 points per side")
        points = grid_points(self.preset, self.config, grid)
        args = [*MAGNASKETCH, "calibrate-board", "--uri", uri,
                "-o", str(self.out), "--grid", str(grid)]  # fmt: skip
        if self.config is not None:
            args += ["-c", str(self.config)]
        if self.preset:
            args += ["--preset", self.preset]
        self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, start_new_session=True,
                                      env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
        self.step = 0
        self.events.emit("calib-start", uri=uri, grid=grid, points=points)
        threading.Thread(target=self._relay, args=(self._proc,), daemon=True).start()
        return points

    def measured(self) -> None:
        """The drone is on the point asked for: measure it (Enter to calibrate-board)."""
        proc = self._proc
        if proc is None or proc.poll() is not None or proc.stdin is None:
            raise UserError("no board calibration is running")
        proc.stdin.write(b"\n")
        proc.stdin.flush()

    def cancel(self) -> None:
        """Stop the calibration (nothing is written)."""
        if self.running and self._proc is not None:
            self._proc.terminate()

    def _relay(self, proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        buf, lines = "", []
        fd = proc.stdout.fileno()
        while True:
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            buf += chunk.decode("utf-8", "replace")
            *done, buf = buf.split("\n")
            for ln in (d.rstrip() for d in done):
                if ln and PROMPT not in ln:
                    lines.append(ln)
                    self.events.emit("calib-line", text=ln)
            if PROMPT in buf:  # a prompt waits for Enter (no newline until then)
                self.step += 1
                self.events.emit("calib-prompt", step=self.step,
                                 text=buf.strip().rstrip(":").replace("press Enter", "press Measured"))
                buf = ""
        proc.wait()
        ok = proc.returncode == 0
        text = self.out.read_text() if ok and self.out.is_file() else ""
        self.events.emit("calib-done", ok=ok, lines=lines, board_toml=text,
                         message="" if ok else (lines[-1] if lines else "calibration stopped"))  # fmt: skip
