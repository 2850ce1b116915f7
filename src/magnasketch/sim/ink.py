"""The simulated board's ink as an image: from a virtual drone's board, or redrawn from a log."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from magnasketch.config import Config

if TYPE_CHECKING:
    pass


def ink_from_log(log_path: Path, cfg: Config, png: Path) -> bool:
    """Draw the ink from a log's stylus-tip samples (rows with ink = 1), as the board would."""
    from magnasketch.flightlog import read_flight_log
    from magnasketch.sim.inkboard import InkBoard

    log = read_flight_log(log_path)
    ink = log.col("ink")
    xy = log.cols("tip_x", "tip_y")
    ok = np.isfinite(ink) & np.all(np.isfinite(xy), axis=1)
    if not ok.any():
        return False
    board = InkBoard.for_config(cfg)
    gap = np.where(ink[ok] > 0.5, 0.0, 1.0)
    board.add(xy[ok, 0], xy[ok, 1], gap)
    board.render_png(png)
    return True
