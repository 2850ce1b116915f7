"""Small signal filters shared by the planner, the optimiser and the setpoint compensation."""

from __future__ import annotations

import numpy as np


def moving_average(x: np.ndarray, taps: int) -> np.ndarray:
    """Centred (zero-phase) moving average over ``taps`` (odd) rows of ``x`` (N, k), holding the first
    and last rows beyond the ends. Averages of vectors never exceed the largest of them, so speed and
    acceleration limits survive, and an acceleration changes by at most 2 a_max / taps per sample."""
    half = taps // 2
    padded = np.concatenate([np.repeat(x[:1], half, 0), x, np.repeat(x[-1:], half, 0)])
    c = np.cumsum(np.concatenate([np.zeros((1, x.shape[1])), padded]), axis=0)
    return (c[taps:] - c[:-taps]) / taps
