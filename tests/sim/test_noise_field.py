"""The positioning error field and the simulated board calibration that takes most of it out."""

from __future__ import annotations

import dataclasses

import numpy as np

from magnasketch.config import load_config, override
from magnasketch.sim.sensors import DistortionField, simulated_calibration
from magnasketch.sim.vehicle import VirtualCrazyflie


def _board_points() -> np.ndarray:
    gx, gy = np.meshgrid(np.linspace(-0.18, 0.18, 25), np.linspace(-0.13, 0.13, 19))
    return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])


def _left_after(grid: int, seed: int) -> float:
    """Mean |estimate - truth| over the board after a simulated calibration (no drift, jitter)."""
    sim = dataclasses.replace(load_config().sim, lighthouse_bias_m=0.0, lighthouse_jitter_m=0.0)
    f = DistortionField(np.random.default_rng(seed), 0.01, 2.0)
    pose = simulated_calibration(f, sim, np.random.default_rng(seed), (0.4, 0.3), grid)
    p = _board_points()
    return float(np.abs(pose.pos_to_board(p + f(p)) - p).mean())


def test_field_is_cm_scale_and_a_grid_calibration_takes_out_most_of_it() -> None:
    raw = [np.abs(DistortionField(np.random.default_rng(s), 0.01, 2.0)(_board_points())).mean()
           for s in range(10)]  # fmt: skip
    corners = [_left_after(2, s) for s in range(10)]
    grid = [_left_after(3, s) for s in range(10)]
    assert 0.004 < np.mean(raw) < 0.02  # about a centimetre of absolute error, as Lighthouse
    assert np.mean(corners) < 0.5 * np.mean(raw)  # the pose takes out the offset and the yaw
    assert np.mean(grid) < 0.3 * np.mean(corners)  # the 3 x 3 map takes out the tilt and the bowl
    f = DistortionField(np.random.default_rng(0), 0.01, 2.0)
    p = _board_points()
    assert np.abs(f(p[3]) - f(p)[3]).max() < 1e-15  # one point and many agree


def test_the_estimate_is_in_the_calibrated_board_frame() -> None:
    cf = VirtualCrazyflie(load_config(), noise="lighthouse", seed=3)
    est = cf.estimator
    assert est.calibration.map_m  # a 3 x 3 grid (the default) fits a map
    p = _board_points()
    raw = p + est.field(p)
    left = np.linalg.norm(est.calibration.pos_to_board(raw) - p, axis=1)
    assert left.mean() < 0.3 * np.linalg.norm(raw - p, axis=1).mean()
    assert left.max() < 0.003  # drift at calibration time and what the map cannot follow


def test_an_origin_calibration_measures_one_point_and_leaves_the_tilt() -> None:
    """The paper's offsets: the board origin measured once; elsewhere the field's slope remains."""
    sim = dataclasses.replace(load_config().sim, lighthouse_jitter_m=0.0, lighthouse_bias_m=0.0,
                              calibration_placement_m=0.0)  # the tip exactly on the origin
    left = {}
    for how in ("origin", "grid", "none"):
        cfg = dataclasses.replace(
            load_config(), sim=dataclasses.replace(sim, board_calibration=how)
        )
        est = VirtualCrazyflie(cfg, noise="lighthouse", seed=3).estimator
        p = _board_points()
        left[how] = np.abs(est.calibration.pos_to_board(p + est.field(p)) - p)[:, 2]
        at0 = est.calibration.pos_to_board(est.field(np.zeros(3)))
        if how == "origin":
            assert np.abs(at0).max() < 1e-9 and est.calibration.yaw_rad == 0.0
            assert not est.calibration.map_m
    assert left["grid"].mean() < 0.5 * left["origin"].mean() < left["none"].mean()


def test_thrust_base_parameter_changes_the_pid_hover_feed_forward() -> None:
    cfg = load_config()
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, noise="none"))
    cf = VirtualCrazyflie(cfg, noise="none")
    assert cf.get_param("posCtlPid.thrustBase") == cfg.sim.thrust_base_pwm
    cf.set_param("posCtlPid.thrustBase", 42500)
    assert cf.poscon.thrust_base == 42500


def test_the_velocity_estimate_is_the_derivative_of_the_position_estimate() -> None:
    # a Kalman filter fusing distorted positions reports their derivative: the board-frame
    # velocity must not be the true velocity rotated by the calibrated yaw (that mismatch made
    # the controller fight itself by ~1 mm per degree of yaw)
    sim = dataclasses.replace(load_config().sim, lighthouse_jitter_m=0.0, lighthouse_bias_m=0.0,
                              velocity_noise_mps=0.0)  # fmt: skip
    cfg = dataclasses.replace(load_config(), sim=sim)
    est = VirtualCrazyflie(cfg, noise="lighthouse", seed=1).estimator
    assert abs(est.calibration.yaw_rad) > 0.01  # this seed's field turns the fitted board ~1 deg
    p, v, dt = np.array([0.1, -0.05, 0.0]), np.array([0.3, 0.2, -0.05]), 1e-4
    p0, _ = est.update(p - v * dt / 2, v)
    p1, v1 = est.update(p + v * dt / 2, v)
    np.testing.assert_allclose(v1, (p1 - p0) / dt, atol=1e-5)
    assert np.linalg.norm(v1 - est.calibration.vec_to_board(v)) > 1e-3  # not a mere rotation


def test_a_calibration_with_the_tip_held_off_its_marks_maps_that_error_too() -> None:
    """The person's placement error enters the map: the 4 x 4 fit leaves more of the field's
    error (and of its own) than with the tip exactly on every mark."""
    left = {}
    for placement in (0.0, 0.002):
        cfg = override(load_config(), {"sim": {"lighthouse_jitter_m": 0.0, "lighthouse_bias_m": 0.0,
                                               "calibration_placement_m": placement}})  # fmt: skip
        est = VirtualCrazyflie(cfg, noise="lighthouse", seed=3).estimator
        p = _board_points()
        left[placement] = np.abs(est.calibration.pos_to_board(p + est.field(p)) - p)[:, 0:2].max()
    assert left[0.002] > 2 * left[0.0]
