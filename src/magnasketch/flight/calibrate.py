"""``calibrate-board``: carry the drone to the board's corners and fit the board pose.

The drone is held level with its stylus tip on each corner in turn (bottom-left, bottom-right,
top-right, top-left); its position estimate there is averaged. Because the state position is
offset so that z = 0 means "stylus touching" for a level drone, these estimates give the board
pose directly. The result is a TOML file usable with ``--config``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text
from magnasketch.flight.board import BoardPose, fit_board_pose

CORNERS = ("bottom-left", "bottom-right", "top-right", "top-left")


def average_position(backend, seconds: float) -> np.ndarray:  # noqa: ANN001
    """Mean world-frame position estimate over ``seconds`` (the backend's board is identity)."""
    pts = []
    t_end = backend.clock() + seconds
    while backend.clock() < t_end:
        backend.sleep_until(backend.clock() + 0.01)
        tel = backend.telemetry()
        if tel is not None:
            pts.append(tel.pos)
    if not pts:
        raise UserError("no position estimate received: check the link and the positioning system")
    return np.mean(pts, axis=0)


def board_toml(pose: BoardPose, residual_m: float) -> str:
    """The ``[flight]`` settings for a measured pose."""
    o = pose.origin_m
    return (
        f"# measured by magnasketch calibrate-board; corner fit residual {residual_m * 1000:.1f} mm\n"
        "[flight]\n"
        f"board_origin_m = [{o[0]:.4f}, {o[1]:.4f}, {o[2]:.4f}]\n"
        f"board_yaw_rad = {pose.yaw_rad:.5f}\n"
    )


def calibrate_board(
    uri: str,
    cfg: Config,
    out: str | Path,
    *,
    samples_s: float = 1.0,
    prompt: Callable[..., object] = input,
    echo: Callable[[str], object] = print,
    backend=None,  # noqa: ANN001 - injected in tests
) -> tuple[BoardPose, float]:
    """Interactive calibration; writes ``out`` and returns (pose, residual in m)."""
    from magnasketch.flight.crazyflie import CflibBackend

    b = backend or CflibBackend(uri, cfg, BoardPose())
    b.connect()
    try:
        corners = []
        for name in CORNERS:
            prompt(f"hold the drone level with the stylus on the {name} corner, then press Enter",
                   default="", show_default=False)  # fmt: skip
            p = average_position(b, samples_s)
            echo(f"  {name}: ({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f}) m")
            corners.append(p)
    finally:
        b.close()
    pose, res = fit_board_pose(np.array(corners), cfg.board.width_m, cfg.board.height_m)
    atomic_write_text(out, board_toml(pose, res))
    echo(
        f"board centre ({pose.origin_m[0]:+.4f}, {pose.origin_m[1]:+.4f}, {pose.origin_m[2]:+.4f})"
        f" m, yaw {math.degrees(pose.yaw_rad):.2f} deg, residual {res * 1000:.1f} mm -> {out}"
    )
    if res > 0.01:
        echo("warning: residual above 1 cm: check board.width_m / height_m and the corner order")
    return pose, res
