"""The paper's two ways of timing a stroke, kept for comparison.

* finite difference: points evenly spaced along the stroke, one per step, so the speed is the
  constant ``v_max`` from the first point to the last (it starts and stops instantly);
* inverse curvature: the speed is ``v_max / (1 + r * kappa)``, fast on straights and slow on
  tight curves, with ``kappa`` the discrete curvature of the evenly resampled stroke.

Neither limits acceleration: that is what the comparison shows.
"""

from __future__ import annotations

import numpy as np

from magnasketch.planning.segments import Timed


def arc_lengths(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length (m) at each point of a polyline."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def resample(points: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points evenly spaced by about ``spacing_m`` along the polyline (ends kept) and their s."""
    s = arc_lengths(points)
    n = max(2, int(np.ceil(s[-1] / spacing_m)) + 1)
    s_new = np.linspace(0.0, s[-1], n)
    pts = np.column_stack([np.interp(s_new, s, points[:, k]) for k in range(points.shape[1])])
    return pts, s_new


def discrete_curvature(points: np.ndarray) -> np.ndarray:
    """Curvature (1/m) at each point: turning angle over the mean neighbouring segment length."""
    k = np.zeros(len(points))
    if len(points) < 3:
        return k
    d = np.diff(points, axis=0)
    length = np.linalg.norm(d, axis=1)
    u = d / np.maximum(length, 1e-15)[:, None]
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0))
    k[1:-1] = turn / np.maximum(0.5 * (length[:-1] + length[1:]), 1e-15)
    return k


def finite_difference_stroke(points: np.ndarray, v_max: float, stroke: int) -> Timed:
    """The stroke traversed at constant ``v_max`` (m/s), as the paper's FD waypoints are."""
    s = arc_lengths(points)
    return Timed(kind="stroke", t=s / v_max, points=points, pen=1, stroke=stroke)


def inverse_curvature_stroke(
    points: np.ndarray, v_max: float, radius_m: float, spacing_m: float, stroke: int
) -> Timed:
    """The stroke with speed ``v_max / (1 + radius_m * kappa)`` (m/s), kappa from even points."""
    pts, s = resample(points, spacing_m)
    speed = v_max / (1.0 + radius_m * discrete_curvature(pts))
    ds = np.diff(s)
    dt = 2 * ds / (speed[:-1] + speed[1:])
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return Timed(kind="stroke", t=t, points=pts, pen=1, stroke=stroke)
