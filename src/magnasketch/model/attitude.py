"""Quaternion helpers (scalar first, body->world unless the name says xyzw).

The error-state map (``compose``, ``difference``) is in :mod:`magnasketch.model.errorstate`. The
array functions are plain numpy and expect unit quaternions (:func:`normalized` makes them so);
``yaw_wxyz``, ``yaw_xyzw`` and ``euler_deg_xyzw`` take one real quaternion and return Python
floats. Euler angles are ZYX (roll about x, pitch about y, yaw about z, standard signs). The
firmware's numba loop has its own copy of the Euler formulas
(:func:`magnasketch.firmware.stabilizer.euler_legacy_deg`).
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


def normalized(q: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) scaled to unit length."""
    q = np.asarray(q, float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def euler_deg(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (deg) (..., 3) of unit scalar-first quaternions (..., 4)."""
    q = np.asarray(q, float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3,))
    out[..., 0] = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    out[..., 1] = np.arcsin(np.minimum(np.maximum(2 * (w * y - z * x), -1.0), 1.0))
    out[..., 2] = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(out, out=out)


def euler_deg_xyzw(q: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (deg) of one unit scalar-last quaternion [x, y, z, w]."""
    x, y, z, w = q
    roll, pitch, yaw = euler_deg(np.array([w, x, y, z], float))
    return float(roll), float(pitch), float(yaw)


def euler_deg_to_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (deg, (N,) each) -> (N, 4) unit quaternions, scalar first."""
    r, p, y = (np.radians(np.asarray(a, float)) / 2 for a in (roll, pitch, yaw))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.column_stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """Angle (deg) between body z and world z, shape (...), of unit scalar-first quaternions
    (..., 4)."""
    q = np.asarray(q, float)
    qx, qy = q[..., 1], q[..., 2]
    return np.degrees(np.arccos(np.minimum(np.maximum(1.0 - 2.0 * (qx**2 + qy**2), -1.0), 1.0)))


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
