"""The onboard state estimate as the controller sees it: Lighthouse + Kalman, simplified.

Position = truth + a position-dependent error field (the positioning system's room-scale distortion,
SD ``lighthouse_field_m``, wavelength ``lighthouse_field_scale_m``; with ``board_calibrated`` its
affine part over the board is removed, because the board's pose was measured with the same system)
+ a slow drift (first-order Gauss-Markov, SD ``lighthouse_bias_m``, correlation time
``lighthouse_bias_tau_s``) + white jitter (SD ``lighthouse_jitter_m`` per axis).
Velocity = truth + white noise. Attitude and gyro come from the IMU: truth (+ gyro noise, drawn by
the vehicle). With ``noise = "none"`` the estimate is the truth. Board frame, m, m/s.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from magnasketch.config.sim import SimConfig
from magnasketch.errors import UserError

NOISE_MODELS = ("lighthouse", "none")


class DistortionField:
    """A smooth random vector field (sum of plane waves) over the board frame, m -> m."""

    def __init__(
        self, rng: np.random.Generator, sd_m: float, scale_m: float, board_wh_m: tuple[float, float],
        calibrated: bool, waves: int = 8,
    ) -> None:  # fmt: skip
        d = rng.normal(size=(3, waves, 3))
        d /= np.linalg.norm(d, axis=2, keepdims=True)
        self.k = d * (2 * math.pi / scale_m) * rng.uniform(0.6, 1.4, size=(3, waves, 1))
        self.phase = rng.uniform(0, 2 * math.pi, size=(3, waves))
        self.amp = sd_m * math.sqrt(2.0 / waves)
        self.affine = np.zeros((3, 4))
        if calibrated and sd_m > 0:  # what a board pose measured in this field absorbs
            w, h = board_wh_m
            gx, gy = np.meshgrid(np.linspace(-w / 2, w / 2, 9), np.linspace(-h / 2, h / 2, 7))
            pts = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
            M = np.column_stack([pts, np.ones(len(pts))])
            self.affine = np.linalg.lstsq(M, self._raw(pts), rcond=None)[0].T

    def _raw(self, p: np.ndarray) -> np.ndarray:
        arg = np.einsum("awj,nj->naw", self.k, p) + self.phase
        return self.amp * np.sin(arg).sum(axis=2)

    def __call__(self, p: np.ndarray) -> np.ndarray:
        """The error (3,) or (N, 3) at board-frame position(s) p."""
        pts = np.atleast_2d(p)
        out = self._raw(pts) - np.column_stack([pts, np.ones(len(pts))]) @ self.affine.T
        return out[0] if np.ndim(p) == 1 else out


class LighthouseEstimator:
    """Produces (position, velocity) estimates at the position-loop rate."""

    def __init__(
        self, cfg: SimConfig, noise: str, rng: np.random.Generator, dt: float,
        board_wh_m: tuple[float, float] = (0.40, 0.30),
    ) -> None:  # fmt: skip
        if noise not in NOISE_MODELS:
            raise UserError(
                f"unknown noise model {noise!r}: choose one of {', '.join(NOISE_MODELS)}"
            )
        self.on = noise == "lighthouse"
        self.cfg = cfg
        self.rng = rng
        self.dt = dt
        self.bias = (
            rng.normal(0.0, cfg.lighthouse_bias_m, 3)
            if self.on and cfg.lighthouse_bias_m > 0
            else np.zeros(3)
        )
        self.field = DistortionField(
            rng, cfg.lighthouse_field_m if self.on else 0.0, cfg.lighthouse_field_scale_m,
            board_wh_m, cfg.board_calibrated,
        )  # fmt: skip
        self._phi = (
            math.exp(-dt / cfg.lighthouse_bias_tau_s) if cfg.lighthouse_bias_tau_s > 0 else 0.0
        )
        nd = int(round(cfg.estimate_delay_s / dt))
        self._hist: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=nd + 1)
        self.pos = np.zeros(3)
        self.vel = np.zeros(3)
        self._reset_var = 0.0
        self._var_decay = math.exp(-dt / 0.3)

    @property
    def variance(self) -> np.ndarray:
        """Reported position variance per axis (m^2), like ``kalman.varPX/PY/PZ``: large right
        after a reset (0.01 m^2), converging with a 0.3 s time constant."""
        s = self.cfg.lighthouse_jitter_m if self.on else 1e-4
        return np.full(3, s * s + self._reset_var)

    def reset(self) -> None:
        """``kalman.resetEstimation``: forget history, variance jumps up and re-converges; the
        bias is a property of the positioning system and stays."""
        self._hist.clear()
        self._reset_var = 0.01

    def update(self, true_pos: np.ndarray, true_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """New estimate from the true position and velocity."""
        pos = np.array(true_pos, float)
        vel = np.array(true_vel, float)
        self._reset_var *= self._var_decay
        if self.on:
            c = self.cfg
            self.bias = self._phi * self.bias + math.sqrt(1 - self._phi**2) * self.rng.normal(
                0.0, c.lighthouse_bias_m, 3
            )
            pos = pos + self.field(pos) + self.bias + self.rng.normal(0.0, c.lighthouse_jitter_m, 3)
            vel = vel + self.rng.normal(0.0, c.velocity_noise_mps, 3)
        self._hist.append((pos, vel))
        self.pos, self.vel = self._hist[0]
        return self.pos, self.vel
