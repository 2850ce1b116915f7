"""The board's pose in the positioning system's frame: the one place where offsets are applied.

Board frame: origin at the board centre, x right, y up (on the board), z up, z = 0 where the stylus
just touches the drawing surface for a level drone. World frame: the positioning system's
(Lighthouse / motion capture), z up. The board is horizontal; its pose is the world position of its
origin and the yaw of its x axis about world z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from magnasketch.config import FlightConfig
from magnasketch.errors import UserError


@dataclass(frozen=True)
class BoardPose:
    """origin_m: board origin in the world frame (m); yaw_rad: board x axis yaw in the world."""

    origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0

    @classmethod
    def from_config(cls, fc: FlightConfig) -> BoardPose:
        """The pose in the flight configuration."""
        return cls(tuple(float(v) for v in fc.board_origin_m), float(fc.board_yaw_rad))  # type: ignore[arg-type]

    @property
    def _rot(self) -> np.ndarray:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def pos_to_world(self, p: np.ndarray) -> np.ndarray:
        """Board-frame positions (..., 3) in m to world-frame positions."""
        return np.asarray(p, float) @ self._rot.T + np.asarray(self.origin_m)

    def pos_to_board(self, p: np.ndarray) -> np.ndarray:
        """World-frame positions (..., 3) in m to board-frame positions."""
        return (np.asarray(p, float) - np.asarray(self.origin_m)) @ self._rot

    def vec_to_world(self, v: np.ndarray) -> np.ndarray:
        """Rotate free vectors (velocity, acceleration) from the board to the world frame."""
        return np.asarray(v, float) @ self._rot.T

    def vec_to_board(self, v: np.ndarray) -> np.ndarray:
        """Rotate free vectors from the world to the board frame."""
        return np.asarray(v, float) @ self._rot

    def quat_to_world(self, q_xyzw: np.ndarray) -> np.ndarray:
        """Body-to-board quaternion(s) [x, y, z, w] to body-to-world (scalar last)."""
        return _yaw_mul(self.yaw_rad, np.asarray(q_xyzw, float))

    def quat_to_board(self, q_xyzw: np.ndarray) -> np.ndarray:
        """Body-to-world quaternion(s) [x, y, z, w] to body-to-board (scalar last)."""
        return _yaw_mul(-self.yaw_rad, np.asarray(q_xyzw, float))

    def yaw_to_world(self, yaw_rad: float) -> float:
        """A heading in the board frame (rad) to the world frame."""
        return float(yaw_rad + self.yaw_rad)

    def yaw_to_board(self, yaw_rad: float) -> float:
        """A heading in the world frame (rad) to the board frame."""
        return float(yaw_rad - self.yaw_rad)


def _yaw_mul(yaw: float, q: np.ndarray) -> np.ndarray:
    """Left-multiply [x, y, z, w] quaternions by a rotation of ``yaw`` about z."""
    cz, sz = math.cos(yaw / 2), math.sin(yaw / 2)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    # (0, 0, sz, cz) * (x, y, z, w)
    return np.stack([cz * x - sz * y, cz * y + sz * x, cz * z + sz * w, cz * w - sz * z], axis=-1)


def parse_board(text: str) -> BoardPose:
    """Parse ``"x,y,z"`` or ``"x,y,z,yaw_deg"`` (m, m, m, degrees) from the command line."""
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (3, 4) or not all(math.isfinite(v) for v in vals):
        raise UserError(
            f"--board {text!r}: give the board origin in the positioning frame as x,y,z "
            "or x,y,z,yaw_deg (metres, degrees), e.g. --board 0.3,-0.15,0.0,90"
        )
    yaw = math.radians(vals[3]) if len(vals) == 4 else 0.0
    return BoardPose((vals[0], vals[1], vals[2]), yaw)


def fit_board_pose(
    corners_world: np.ndarray, width_m: float, height_m: float
) -> tuple[BoardPose, float]:
    """Board pose from its four corners measured in the world frame, and the fit residual (m).

    Corners in the order bottom-left, bottom-right, top-right, top-left (board x right, y up), each
    the position estimate with the stylus tip on that corner and the drone level. The pose is the
    least-squares rigid fit (yaw about z and a translation) of the nominal corners of a
    ``width_m`` x ``height_m`` board; z is the mean corner height.
    """
    c = np.asarray(corners_world, float)
    if c.shape != (4, 3) or not np.all(np.isfinite(c)):
        raise UserError("calibration needs four finite corner positions (x, y, z)")
    w, h = width_m / 2, height_m / 2
    nominal = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    spread = np.linalg.norm(c[:, :2] - c[:, :2].mean(0), axis=1)
    if spread.min() < 0.25 * min(width_m, height_m):
        raise UserError(
            "the measured corners are too close together: place the stylus on each corner of "
            "the board in turn (bottom-left, bottom-right, top-right, top-left)"
        )
    a = nominal - nominal.mean(0)
    b = c[:, :2] - c[:, :2].mean(0)
    m = a.T @ b
    yaw = math.atan2(m[0, 1] - m[1, 0], m[0, 0] + m[1, 1])
    pose = BoardPose((*c[:, :2].mean(0).tolist(), float(c[:, 2].mean())), yaw)
    pred = pose.pos_to_world(np.column_stack([nominal, np.zeros(4)]))
    residual = float(np.sqrt(np.mean(np.sum((pred - c) ** 2, axis=1))))
    return pose, residual
