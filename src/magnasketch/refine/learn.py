"""One learning step: from a flight's error to the next setpoints (iterative learning control).

u_next = u + gain * Q(L(S(e))): ``e`` (N, 3) is the flight's error against the trajectory
(:class:`magnasketch.refine.measure.Tracking`). S keeps the part of it that repeats from flight
to flight (``structured``, the default): a drone that differs from the model (thrust, mass,
motors, delays, friction) makes an error that, for a drawing slower than the closed loop, is a
combination of the reference's velocity, acceleration and jerk (the mismatch's frequency response
expanded about zero), plus the stylus friction (along the direction of motion), a turn of the
velocity (cross-coupling) and an offset, per axis; these 12 coefficients are fitted to the whole
flight by least squares, which averages out the estimate's noise that a single flight's error is
mostly made of (``free``: e itself). L inverts the closed-loop model (regularised, in the
frequency domain, :func:`magnasketch.compensation.deconvolve`), Q is a zero-phase low-pass (a
Butterworth filter run forwards and backwards: no lag, and the frequencies where the model is least
trustworthy are not learned), and the gain < 1 damps each step so that a model that is off in
gain or delay still converges. The change is tapered to zero at both ends, where the drone is
held. Board frame, m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from magnasketch.compensation import deconvolve, end_taper
from magnasketch.reference import Reference
from magnasketch.refine.measure import Tracking
from magnasketch.refine.model import ClosedLoopModel
from magnasketch.refine.signals import lowpass_zero_phase
from magnasketch.trajectory import Trajectory

MODES = ("structured", "free")


@dataclass(frozen=True)
class LearningSettings:
    """How the setpoints are updated after each flight, and the in-flight bound."""

    gain: float = 0.6
    """Share of the model's correction applied per flight (0 < gain <= 1)."""
    mode: str = "structured"
    """What of the error is learned: 'structured' (its repeatable part, see the module doc) or
    'free' (all of it, low-passed)."""
    cutoff_hz: float = 1.5
    """Low-pass corner (Hz) of the correction (zero-phase). The drawing controllers' closed loop
    has a bandwidth of about 1 Hz at the stylus; above it a flight's error is mostly estimate
    noise (in the simulator with Lighthouse noise, 3 Hz made the ink worse than draw's own)."""
    regularisation: float = 0.02
    """Tikhonov weight of the model inversion (relative to a unit-gain response): where the
    closed loop's gain |G| is below about its square root (above ~1.5 Hz for the drawing
    controllers), the step shrinks to a gradient step instead of inverting, so the noise of one
    flight is not amplified there (draw's noise-free learning uses 3e-3)."""
    learn_z: bool = True
    """Also correct the height (learned in full, low-passed). A drone with more or less thrust
    than the model floats above the board or drags the stylus at the lifts; in the simulator with
    Lighthouse noise (text:hi, 3 flights) this took thrust +10 % from 0.2 % coverage to 84 %, and
    thrust -10 % from 18 % stray ink to 1.6 %."""
    max_change_m: float = 0.02
    """No setpoint moves further than this (m, per axis) from where draw put it."""
    bound_m: float = 0.01
    """In flight: land early if the estimated tip is further than this from the drawing ..."""
    bound_s: float = 0.1
    """... for this long (s)."""
    noise_sd_m: float = 0.0
    """The estimate's position noise SD per axis (m): the structured step keeps only what
    stands out of it (refine sets it from ``sim.lighthouse_jitter_m``; 0 = keep everything)."""
    noise_tau_s: float = 0.0
    """... and its correlation time (s)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.gain <= 1.0:
            raise ValueError(f"learning gain {self.gain}: must be in (0, 1]")
        if self.cutoff_hz <= 0 or self.max_change_m <= 0 or self.bound_m <= 0:
            raise ValueError("cutoff_hz, max_change_m and bound_m must be positive")
        if self.mode not in MODES:
            raise ValueError(f"learning mode {self.mode!r}: use one of {', '.join(MODES)}")


def regressors(ref: Reference) -> list[np.ndarray]:
    """Per axis x, y: the (N, 6) signals the repeatable error is made of: an offset, the
    reference's velocity, acceleration and jerk, its direction of motion and the other axis's
    velocity (a turn), each scaled to unit RMS (a zero column stays zero)."""
    v, a = np.asarray(ref.vel, float)[:, 0:2], np.asarray(ref.acc, float)[:, 0:2]
    j = lowpass_zero_phase(np.gradient(a, ref.dt, axis=0), ref.dt, 5.0)
    speed = np.linalg.norm(v, axis=1, keepdims=True)
    direction = v / np.maximum(speed, 0.01)  # ramps in below 1 cm/s, like friction does
    out = []
    for c in (0, 1):
        cols = np.column_stack([np.ones(len(v)), v[:, c], a[:, c], j[:, c], direction[:, c],
                                (-1.0 if c == 0 else 1.0) * v[:, 1 - c]])  # fmt: skip
        rms = np.sqrt(np.mean(cols**2, axis=0))
        out.append(cols / np.where(rms > 0, rms, 1.0))
    return out


def systematic_error(track: Tracking, ref: Reference, ridge: float = 1e-3,
                     noise_sd_m: float = 0.0, noise_tau_s: float = 0.0,
                     wald_min: float = 16.8) -> np.ndarray:  # fmt: skip
    """The repeatable part (N, 2) of the x-y error of ``track``: least squares on the
    :func:`regressors` over the observed samples (the ink ones weighted 1, the others 0.3).
    With a measurement noise (``noise_sd_m`` per axis, correlated over ``noise_tau_s``: the
    configured Lighthouse jitter), an axis's fit is kept only if it stands out of that noise
    jointly (Wald statistic of its six coefficients against their noise-only covariance at
    least ``wald_min``, the 99 % point of chi-square with 6 degrees of freedom): at the noise
    floor (a drone the model already describes) the step is then zero instead of a fit to one
    flight's noise."""
    w = np.where(track.inking, 1.0, 0.3) * track.observed
    out = np.zeros((len(w), 2))
    r = math.exp(-ref.dt / noise_tau_s) if noise_tau_s > 0 else 0.0
    inflation = (1 + r) / (1 - r)  # the variance of a mean of AR(1) noise, per sample
    for c, phi in enumerate(regressors(ref)):
        sw = np.sqrt(w)[:, None]
        a, b = phi * sw, track.error[:, c] * sw[:, 0]
        h = a.T @ a + ridge * max(float(w.sum()), 1.0) * np.eye(a.shape[1])
        theta = np.linalg.solve(h, a.T @ b)
        if noise_sd_m > 0:
            hi = np.linalg.inv(h)
            cov = hi @ (a.T @ a) @ hi * noise_sd_m**2 * inflation
            wald = float(theta @ np.linalg.solve(cov + 1e-30 * np.eye(len(theta)), theta))
            if wald < wald_min:  # jointly: the regressors are collinear (velocity, direction)
                theta = np.zeros_like(theta)
        out[:, c] = phi @ theta
    return out


def correction(
    track: Tracking, traj: Trajectory, ref: Reference, model: ClosedLoopModel,
    settings: LearningSettings, gain: float | None = None, learn_z: bool | None = None,
) -> np.ndarray:  # fmt: skip
    """The setpoint change (N, 3; m) after a flight of ``traj`` measured as ``track``;
    ``learn_z`` overrides ``settings.learn_z`` (refine learns the height only while the stylus
    contact is not as planned)."""
    k = settings.gain if gain is None else gain
    e = np.asarray(track.error, float)
    exy = (systematic_error(track, ref, noise_sd_m=settings.noise_sd_m,
                            noise_tau_s=settings.noise_tau_s)
           if settings.mode == "structured" else e[:, 0:2])  # fmt: skip
    step = np.zeros_like(e)
    step[:, 0:2] = deconvolve(exy, model.g_xy, settings.regularisation)
    if settings.learn_z if learn_z is None else learn_z:
        step[:, 2:3] = deconvolve(e[:, 2:3], model.g_z, settings.regularisation)
    step = lowpass_zero_phase(step, traj.dt, settings.cutoff_hz)
    return k * end_taper(traj.pos)[:, None] * step
