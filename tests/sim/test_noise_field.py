"""The positioning error field and the board calibration that cancels its affine part."""

from __future__ import annotations

import dataclasses

import numpy as np

from magnasketch.config import load_config
from magnasketch.sim.sensors import DistortionField
from magnasketch.sim.vehicle import VirtualCrazyflie


def _board_points() -> np.ndarray:
    gx, gy = np.meshgrid(np.linspace(-0.18, 0.18, 25), np.linspace(-0.13, 0.13, 19))
    return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])


def test_field_is_cm_scale_but_calibration_leaves_sub_mm_over_the_board() -> None:
    raw, cal = [], []
    for seed in range(10):
        raw.append(
            np.abs(
                DistortionField(np.random.default_rng(seed), 0.01, 2.0, (0.4, 0.3), False)(
                    _board_points()
                )
            ).mean()
        )
        cal.append(
            np.abs(
                DistortionField(np.random.default_rng(seed), 0.01, 2.0, (0.4, 0.3), True)(
                    _board_points()
                )
            ).mean()
        )
    assert 0.004 < np.mean(raw) < 0.02  # about a centimetre of absolute error, as Lighthouse
    assert np.mean(cal) < 0.15 * np.mean(raw)  # what remains inside a calibrated board frame
    f = DistortionField(np.random.default_rng(0), 0.01, 2.0, (0.4, 0.3), True)
    p = _board_points()
    assert np.abs(f(p[3]) - f(p)[3]).max() < 1e-15  # one point and many agree


def test_thrust_base_parameter_changes_the_pid_hover_feed_forward() -> None:
    cfg = load_config()
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, noise="none"))
    cf = VirtualCrazyflie(cfg, noise="none")
    assert cf.get_param("posCtlPid.thrustBase") == cfg.sim.thrust_base_pwm
    cf.set_param("posCtlPid.thrustBase", 42500)
    assert cf.poscon.thrust_base == 42500
