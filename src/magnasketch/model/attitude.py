"""Quaternion helpers (scalar first, body->world) and the 12-state error-state map.

The error state is [dr (3), phi (3), dv (3), dw (3)] with the attitude error as Rodrigues parameters:
q = q0 * [1, phi] / sqrt(1 + phi'phi). All functions work on complex arrays (complex-step
differentiation) and are plain numpy.
"""

from __future__ import annotations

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


def rp_to_quat(phi: np.ndarray) -> np.ndarray:
    """Rodrigues parameters -> unit quaternion."""
    s = np.sqrt(1.0 + np.sum(phi * phi, axis=-1, keepdims=True))
    return np.concatenate([np.ones_like(s), phi], axis=-1) / s


def quat_to_rp(q: np.ndarray) -> np.ndarray:
    """Unit quaternion -> Rodrigues parameters (q and -q give the same)."""
    return q[..., 1:4] / q[..., 0:1]


def euler_to_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw (rad, ZYX intrinsic) -> quaternion, as the paper's code converts."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """Quaternion -> (..., 3) roll, pitch, yaw (rad)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """Angle between body z and world z (deg)."""
    x, y = q[..., 1], q[..., 2]
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1.0, 1.0)))


def compose(x0: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """Full state (…, 13) from a base state x0 (13,) and error state dx (…, 12)."""
    q = quat_mul(np.broadcast_to(x0[3:7], dx.shape[:-1] + (4,)), rp_to_quat(dx[..., 3:6]))
    return np.concatenate(
        [x0[0:3] + dx[..., 0:3], q, x0[7:10] + dx[..., 6:9], x0[10:13] + dx[..., 9:12]], axis=-1
    )


def difference(x: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Error state (…, 12) of x (…, 13) relative to the base state x0 (13,)."""
    qe = quat_mul(np.broadcast_to(quat_conj(x0[3:7]), x.shape[:-1] + (4,)), x[..., 3:7])
    return np.concatenate(
        [x[..., 0:3] - x0[0:3], quat_to_rp(qe), x[..., 7:10] - x0[7:10], x[..., 10:13] - x0[10:13]],
        axis=-1,
    )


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
