"""Quaternion helpers: Euler angles, tilt and rotation matrices against known rotations."""

from __future__ import annotations

import numpy as np

from magnasketch.model.attitude import (
    euler_deg,
    euler_deg_to_quat,
    euler_deg_xyzw,
    normalized,
    rotation_matrices,
    tilt_deg,
)


def test_euler_from_quaternion_scalar_first() -> None:
    s = np.sqrt(0.5)
    c, h = np.cos(np.radians(30)), np.sin(np.radians(30))  # pitch 60 deg (90 is gimbal lock)
    q = np.array([[1, 0, 0, 0], [s, s, 0, 0], [c, 0, h, 0], [s, 0, 0, s], [0, 0, 0, 1.0]])
    e = euler_deg(q)
    np.testing.assert_allclose(e[:4], [[0, 0, 0], [90, 0, 0], [0, 60, 0], [0, 0, 90]], atol=1e-9)
    assert abs(abs(e[4, 2]) - 180) < 1e-9
    rng = np.random.default_rng(1)
    ang = rng.uniform([-80, -80, -170], [80, 80, 170], size=(50, 3))
    np.testing.assert_allclose(euler_deg(euler_deg_to_quat(*ang.T)), ang, atol=1e-9)
    assert np.allclose(euler_deg_xyzw(np.roll(q[2], -1)), [0, 60, 0])  # [x, y, z, w]


def test_tilt_is_the_angle_of_body_z_and_ignores_yaw() -> None:
    q = euler_deg_to_quat(np.array([30.0, 0, 3]), np.array([0, 40.0, 4]), np.array([0, 0, 120.0]))
    want = [30.0, 40.0, np.degrees(np.arccos(np.cos(np.radians(3)) * np.cos(np.radians(4))))]
    np.testing.assert_allclose(tilt_deg(q), want, atol=1e-9)
    np.testing.assert_allclose(tilt_deg(normalized(3.0 * q)), want, atol=1e-9)


def test_rotation_matrix_from_scalar_first_quaternion() -> None:
    s = np.sqrt(0.5)
    r = rotation_matrices(np.array([[s, 0, 0, s]]))[0]  # 90 deg about z
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-12)
