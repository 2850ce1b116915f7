"""Measuring a log's positioning jitter, and the simulated estimator producing what was measured."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.sim.noisefit import fit_jitter
from magnasketch.sim.sensors import LighthouseEstimator


def _path(n: int) -> np.ndarray:
    """A smooth figure-8-like path (m), 10 ms rows."""
    t = np.arange(n) * 0.01
    return np.column_stack([0.2 * np.sin(0.6 * t), 0.1 * np.sin(1.2 * t), 0.01 * np.sin(0.3 * t)])


def _ar1(rng: np.random.Generator, n: int, sd: np.ndarray, tau: float) -> np.ndarray:
    phi = math.exp(-0.01 / tau)
    out = np.zeros((n, 3))
    out[0] = rng.normal(size=3) * sd
    for k in range(1, n):
        out[k] = phi * out[k - 1] + math.sqrt(1 - phi**2) * rng.normal(size=3) * sd
    return out


def test_fit_recovers_correlated_per_axis_noise_on_a_moving_drone() -> None:
    sd = np.array([0.004, 0.001, 0.003])
    est = _path(4000) + _ar1(np.random.default_rng(1), 4000, sd, 0.04)
    f = fit_jitter(est)
    got = f["lighthouse_jitter_m"] * np.asarray(f["lighthouse_jitter_axes"])
    assert got == pytest.approx(sd, rel=0.15)
    assert f["lighthouse_jitter_tau_s"] == pytest.approx(0.04, rel=0.3)
    white = fit_jitter(_path(4000) + np.random.default_rng(2).normal(0, 5e-4, (4000, 3)))
    assert white["lighthouse_jitter_tau_s"] < 0.006  # white noise: (almost) no correlation
    assert white["lighthouse_jitter_m"] == pytest.approx(5e-4, rel=0.15)
    assert fit_jitter(_path(4000))["lighthouse_jitter_m"] < 1e-5  # a smooth path is not noise
    with pytest.raises(ValueError, match="rows"):
        fit_jitter(_path(100))


def test_simulated_estimate_has_the_jitter_it_was_given() -> None:
    sim = dataclasses.replace(
        load_config().sim, lighthouse_field_m=0.0, lighthouse_bias_m=0.0, board_calibration="none",
        lighthouse_jitter_m=0.002, lighthouse_jitter_tau_s=0.04,
        lighthouse_jitter_axes=(1.5, 0.5, 1.0),
    )  # fmt: skip
    est = LighthouseEstimator(sim, "lighthouse", np.random.default_rng(3), 0.01)
    path = _path(4000)
    out = np.array([est.update(p, np.zeros(3))[0] for p in path])
    f = fit_jitter(out)
    got = f["lighthouse_jitter_m"] * np.asarray(f["lighthouse_jitter_axes"])
    assert got == pytest.approx([0.003, 0.001, 0.002], rel=0.15)
    assert f["lighthouse_jitter_tau_s"] == pytest.approx(0.04, rel=0.3)
    # the filter's position variance is within its clamp and below one measurement's
    pv = est.position_variance
    assert np.all(pv >= 1e-6) and np.all(pv <= np.array([0.003, 0.001, 0.002]) ** 2)
