"""Quaternion helpers (scalar first, body->world unless the name says xyzw).

The error-state map (``compose``, ``difference``) is in :mod:`magnasketch.model.errorstate`. The
array functions are plain numpy; ``yaw_wxyz``, ``yaw_xyzw`` and ``euler_deg_xyzw`` take one real
quaternion and return Python floats.
"""

from __future__ import annotations

import math

import numpy as np


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (scalar first)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion)."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def yaw_wxyz(q: np.ndarray) -> float:
    """Heading (rad, ZYX yaw) of one scalar-first quaternion [w, x, y, z]."""
    w, x, y, z = (float(v) for v in q)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def yaw_xyzw(q: np.ndarray) -> float:
    """Heading (rad, ZYX yaw) of one scalar-last quaternion [x, y, z, w]."""
    x, y, z, w = q
    return yaw_wxyz((w, x, y, z))


def euler_deg_xyzw(q: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (deg, ZYX, standard signs) of one scalar-last quaternion [x, y, z, w]."""
    x, y, z, w = (float(v) for v in q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = yaw_wxyz((w, x, y, z))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """R(q) (N, 3, 3), body to world, for scalar-first rows of q (N, 4)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1),
        ],
        axis=1,
    )


def to_body(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(q)' v for rows of q (N, 4) and v (N, 3)."""
    return np.einsum("nji,nj->ni", rotation_matrices(q), v)


def to_world(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(q) v for rows of q (N, 4) and v (N, 3)."""
    return np.einsum("nij,nj->ni", rotation_matrices(q), v)


def thrust_attitude(acc: np.ndarray, yaw: np.ndarray, g: float) -> np.ndarray:
    """Quaternions (N, 4) whose body z points along acc + g z (differential flatness), with yaw."""
    f = acc + np.array([0.0, 0.0, g])
    zb = f / np.linalg.norm(f, axis=1, keepdims=True)
    xc = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    yb = np.cross(zb, xc)
    yb /= np.linalg.norm(yb, axis=1, keepdims=True)
    xb = np.cross(yb, zb)
    R = np.stack([xb, yb, zb], axis=2)
    return rot_to_quat(R)


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) -> quaternions (N, 4), scalar first, w >= 0."""
    tr = np.trace(R, axis1=1, axis2=2)
    w = np.sqrt(np.maximum(0.0, 1 + tr)) / 2
    x = np.sqrt(np.maximum(0.0, 1 + R[:, 0, 0] - R[:, 1, 1] - R[:, 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1 - R[:, 0, 0] + R[:, 1, 1] - R[:, 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1 - R[:, 0, 0] - R[:, 1, 1] + R[:, 2, 2])) / 2
    x = np.copysign(x, R[:, 2, 1] - R[:, 1, 2])
    y = np.copysign(y, R[:, 0, 2] - R[:, 2, 0])
    z = np.copysign(z, R[:, 1, 0] - R[:, 0, 1])
    q = np.stack([w, x, y, z], axis=1)
    return q / np.linalg.norm(q, axis=1, keepdims=True)
