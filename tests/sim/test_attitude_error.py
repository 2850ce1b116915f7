"""The attitude estimate's roll/pitch error: its statistics, and that the drone holds it as a tilt."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.firmware.stabilizer import _perturbed, euler_legacy_deg
from magnasketch.sim.sensors import LighthouseEstimator
from magnasketch.sim.vehicle import VirtualCrazyflie


def _errors(noise: str, n: int, alone: bool = False, **sim: float) -> np.ndarray:
    """The attitude error after each of ``n`` estimator updates; ``alone``: only its own step
    (its stream is its own, so the values are the same, at a fraction of the cost)."""
    cfg = dataclasses.replace(load_config().sim, **sim)
    est = LighthouseEstimator(cfg, noise, np.random.default_rng(1), 0.01)
    out = []
    for _ in range(n):
        if alone:
            est._attitude_step()
        else:
            est.update(np.zeros(3), np.zeros(3))
        out.append(est.attitude_error.copy())
    return np.array(out)


def test_attitude_error_has_the_configured_sd_and_correlation_time() -> None:
    kw = {"attitude_error_deg": 0.5, "attitude_error_tau_s": 1.5}
    # the update steps the attitude error exactly as its own step does
    np.testing.assert_array_equal(_errors("lighthouse", 300, **kw),
                                  _errors("lighthouse", 300, alone=True, **kw))  # fmt: skip
    e = _errors("lighthouse", 60000, alone=True, **kw)
    assert np.degrees(e.std(axis=0)) == pytest.approx(0.5, rel=0.15)
    lag = 150  # one correlation time: correlation 1/e
    r = np.mean([np.corrcoef(e[:-lag, a], e[lag:, a])[0, 1] for a in range(2)])
    assert abs(r - math.exp(-1)) < 0.12
    assert abs(np.corrcoef(e[:, 0], e[:, 1])[0, 1]) < 0.15  # roll and pitch independent


def test_no_attitude_error_without_noise_or_when_set_to_zero() -> None:
    assert not _errors("none", 50).any()
    assert not _errors("lighthouse", 50, attitude_error_deg=0.0).any()


def test_perturbed_attitude_is_a_body_frame_roll_and_pitch() -> None:
    yaw = math.radians(40.0)
    q = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    roll, legacy_pitch, yaw_deg = euler_legacy_deg(_perturbed(q, np.radians([0.5, -0.3])))
    assert abs(roll - 0.5) < 1e-3 and abs(legacy_pitch - 0.3) < 1e-3  # legacy pitch = -pitch
    assert abs(yaw_deg - 40.0) < 0.01


def test_pid_hover_leans_off_its_setpoint_by_the_attitude_error() -> None:
    base = load_config()
    cfg = dataclasses.replace(
        base, sim=dataclasses.replace(base.sim, attitude_error_deg=0.5, attitude_error_tau_s=1e6,
                                      lighthouse_jitter_m=0.0, velocity_noise_mps=0.0,
                                      gyro_noise_radps=0.0)
    )  # fmt: skip
    cf = VirtualCrazyflie(cfg, controller="pid", noise="lighthouse", seed=2)
    cf.hl_takeoff(0.3, 2.0)
    cf.advance(4.0)
    err = cf.estimator.attitude_error  # constant: tau far longer than the flight
    assert np.degrees(np.abs(err)).max() > 0.3
    # still, the true tilt is 0, so the estimate reads the error as a tilt the position loop
    # must be asking for: an offset of error / (Kp_pos * Kp_vel) (2 / s x 25 deg / (m/s)); a
    # roll (body x) moves the drone to +y, a pitch to -x
    gain = cfg.sim.pid_pos_xy[0] * math.radians(cfg.sim.pid_vel_xy[0])  # rad / m
    want = np.array([-err[1], err[0]]) / gain
    got = cf.estimator.pos[:2]
    assert np.linalg.norm(got - want) < 0.25 * np.linalg.norm(want)
    w, x, y, z = cf.x[3:7]
    assert math.degrees(math.hypot(2 * (w * x + y * z), 2 * (w * y - z * x))) < 0.05
