"""Streamed moves: the take-off, the moves between points, the lift and the landing as full-state
setpoints, so that the firmware's commander watchdog guards every airborne phase.

A move is a minimum-jerk (quintic) blend from one point and yaw to another, level attitude, then a
hold at the goal. Board frame, m, m/s, m/s^2; yaw in rad; quaternions [qx, qy, qz, qw].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Setpoints:
    """Rows of full-state setpoints, one per ``dt``."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    quat_xyzw: np.ndarray

    def __len__(self) -> int:
        return len(self.pos)

    @property
    def rates(self) -> np.ndarray:
        """Zero body rates (rad/s)."""
        return np.zeros((len(self), 3))


def yaw_quat_xyzw(yaw_rad: np.ndarray) -> np.ndarray:
    """(N, 4) level attitudes with the given headings, scalar last."""
    y = np.asarray(yaw_rad, float)
    z = np.zeros_like(y)
    return np.column_stack([z, z, np.sin(y / 2), np.cos(y / 2)])


def min_jerk(
    p0: np.ndarray,
    p1: np.ndarray,
    yaw0: float,
    yaw1: float,
    duration_s: float,
    dt_s: float,
    hold_s: float = 0.0,
) -> Setpoints:
    """From rest at ``p0`` (heading ``yaw0``) to rest at ``p1`` (``yaw1``, the short way round) in
    ``duration_s``, then ``hold_s`` at ``p1``. The first row is one ``dt`` into the move."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    n_move = max(1, int(math.ceil(duration_s / dt_s)))
    n_hold = int(math.ceil(hold_s / dt_s))
    dur = n_move * dt_s
    s = np.minimum(np.arange(1, n_move + n_hold + 1) / n_move, 1.0)[:, None]
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / dur
    ddblend = (60 * s - 180 * s**2 + 120 * s**3) / dur**2
    d = p1 - p0
    dyaw = math.remainder(yaw1 - yaw0, 2 * math.pi)
    return Setpoints(
        pos=p0 + blend * d,
        vel=dblend * d,
        acc=ddblend * d,
        quat_xyzw=yaw_quat_xyzw(yaw0 + blend[:, 0] * dyaw),
    )


def move_duration(p0: np.ndarray, p1: np.ndarray, speed_mps: float, min_s: float = 0.5) -> float:
    """Duration (s) of a move at ``speed_mps`` on average, at least ``min_s``."""
    return max(float(np.linalg.norm(np.asarray(p1, float) - np.asarray(p0, float))) / speed_mps,
               min_s)  # fmt: skip
