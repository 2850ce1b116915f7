"""The simulated board's ink as an image: from a virtual drone's board, or redrawn from a log."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.config import Config


def render_ink(vehicle: Any, path: Path) -> bool:
    """Write a virtual drone's ink image (VirtualCrazyflie: ``board.render_png``)."""
    for obj in (vehicle, getattr(vehicle, "board", None)):
        if obj is not None and hasattr(obj, "render_png"):
            obj.render_png(path)
            return True
    return False


def ink_from_log(log_path: Path, cfg: Config, png: Path) -> bool:
    """Draw the ink from a log's stylus-tip samples (rows with ink = 1), as the board would."""
    from magnasketch.flightlog import read_flight_log
    from magnasketch.sim.board import InkBoard

    log = read_flight_log(log_path)
    ink = log.col("ink")
    xy = log.cols("tip_x", "tip_y")
    ok = np.isfinite(ink) & np.all(np.isfinite(xy), axis=1)
    if not ok.any():
        return False
    b, sc = cfg.board, cfg.sim
    board = InkBoard((-b.width_m / 2, b.width_m / 2, -b.height_m / 2, b.height_m / 2),
                     sc.ink_resolution_m, sc.ink_width_m, sc.ink_gap_m)  # fmt: skip
    gap = np.where(ink[ok] > 0.5, 0.0, 1.0)
    board.add(xy[ok, 0], xy[ok, 1], gap)
    board.render_png(png)
    return True
