"""Where the ink sits on the board relative to the strokes: the best rigid placement.

A drawing shifted or turned as a whole is still a good drawing; one distorted is not. The
placement is the rotation and translation (no scale) that, applied to the strokes, best explains
the ink: ink ~ ``centre + R(yaw) (stroke - centre) + offset``, board frame (x, y in m), yaw in
degrees counter-clockwise (from board x towards board y) about ``centre``, the length-weighted
centroid of the strokes. Best means the smallest two-way spatial error: the mean over ink samples
of the distance to the nearest stroke sample together with the mean over stroke samples of the
distance to the nearest ink sample, the error :mod:`magnasketch.results.metrics` reports. Where a
drawing looks the same turned (a circle) the yaw is whatever fits the ink's irregularities best.

The fit: point-to-point ICP from the placement as drawn and from the shift that matches the two
centroids, then, from the better of the two, Nelder-Mead on the two-way mean error itself (ICP
minimises squared distances and barely slides a line along itself, which is where its ends say it
belongs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

FIT_STEP_M = 0.0001
"""Spacing (m) of the dense samples the fit matches to."""
FIT_POINTS = 4000
"""Samples (ink and strokes together) the fit queries per try; a larger drawing is thinned."""
_TOL_M = 1e-6  # (m) converged when the placement moves the drawing's edge less than this
_SIMPLEX_M = 5e-4  # (m) first steps of the polish


@dataclass(frozen=True)
class Placement:
    """Ink ~ ``centre_m + R(yaw_deg) (stroke - centre_m) + offset_m`` (board frame, m, deg)."""

    offset_m: tuple[float, float]
    yaw_deg: float
    centre_m: tuple[float, float]

    def to_strokes(self, ink: np.ndarray) -> np.ndarray:
        """Ink points (N, 2; m, board frame) moved back by the inverse placement onto the
        strokes."""
        c = np.asarray(self.centre_m)
        return c + (np.asarray(ink, float)[:, :2] - c - self.offset_m) @ _rot(self.yaw_deg)


IDENTITY = Placement((0.0, 0.0), 0.0, (0.0, 0.0))


def _rot(yaw_deg: float) -> np.ndarray:
    a = math.radians(yaw_deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def fit_placement(
    ink: np.ndarray,
    strokes: np.ndarray,
    *,
    ink_dense: np.ndarray | None = None,
    strokes_dense: np.ndarray | None = None,
    icp_iter: int = 30,
) -> tuple[Placement, float]:
    """The best rigid placement of ink samples (N, 2; m) on stroke samples (M, 2; m), and its
    two-way mean error (m). Both are sampled alike along their lines (e.g. every 0.5 mm), so that
    each direction weighs by length. ``ink_dense`` / ``strokes_dense``: the same lines sampled
    more finely (about :data:`FIT_STEP_M`), matched to instead of the samples themselves so the
    fit does not snap one sampling onto the other. Needs at least one point in each."""
    ink = np.asarray(ink, float)[:, :2]
    strokes = np.asarray(strokes, float)[:, :2]
    if len(ink) == 0 or len(strokes) == 0:
        raise ValueError("no ink or no strokes to align")
    centre = strokes.mean(axis=0)
    # fit q = R p + t (ink p onto the strokes q) in coordinates centred on the strokes
    p, s = ink - centre, strokes - centre
    p_to = p if ink_dense is None else np.asarray(ink_dense, float)[:, :2] - centre
    s_to = s if strokes_dense is None else np.asarray(strokes_dense, float)[:, :2] - centre
    # every k-th sample of both: the same weighing, at most about FIT_POINTS queries per try
    k = max(1, math.ceil((len(p) + len(s)) / FIT_POINTS))
    reach = max(float(np.abs(np.vstack([p, s])).max()), 1e-3)
    pair = _Pair(p[::k], s[::k], p_to, s_to, reach)
    starts = [np.zeros(3), np.r_[s.mean(axis=0) - p.mean(axis=0), 0.0]]
    x = min((pair.icp(x0, icp_iter) for x0 in starts), key=pair.error)
    x = pair.polish(x)
    if k > 1:
        pair = _Pair(p, s, p_to, s_to, reach)
    theta, t = x[2] / reach, x[:2]
    # ink p = R^T (q - t): about the centre, the strokes turn by -theta and shift by R^T (-t)
    off = _rot(-math.degrees(theta)) @ (-t)
    c = (float(centre[0]), float(centre[1]))
    return Placement((float(off[0]), float(off[1])), -math.degrees(theta), c), pair.error(x)


class _Pair:
    """Ink and stroke samples (centred on the strokes) and the KD-trees of what they match to.

    A placement is x = (t_x, t_y, theta * reach): q = R(theta) p + t moves ink p onto the strokes;
    the angle is scaled by ``reach``, the drawing's size, so all three are metres of motion at
    its edge."""

    def __init__(
        self, p: np.ndarray, s: np.ndarray, p_to: np.ndarray, s_to: np.ndarray, reach: float
    ) -> None:
        self.p, self.s, self.p_to, self.s_to, self.reach = p, s, p_to, s_to, reach
        self.s_tree, self.p_tree = cKDTree(s_to), cKDTree(p_to)

    def _match(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        r = _rot(math.degrees(x[2] / self.reach))
        d1, i1 = self.s_tree.query(self.p @ r.T + x[:2])
        d2, i2 = self.p_tree.query((self.s - x[:2]) @ r)
        return d1, i1, d2, i2

    def error(self, x: np.ndarray) -> float:
        """Two-way mean error (m) of placement x."""
        d1, _, d2, _ = self._match(x)
        return float((d1.sum() + d2.sum()) / (len(d1) + len(d2)))

    def icp(self, x: np.ndarray, iterations: int) -> np.ndarray:
        """Placement after point-to-point ICP from x: a coarse fit that goes a long way from a
        poor start, though it slides along the lines only slowly."""
        for _ in range(iterations):
            _, i1, _, i2 = self._match(x)
            theta, t = _rigid(
                np.vstack([self.p, self.p_to[i2]]), np.vstack([self.s_to[i1], self.s])
            )
            new = np.r_[t, theta * self.reach]
            done = float(np.abs(new - x).max()) < _TOL_M
            x = new
            if done:
                break
        return x

    def polish(self, x: np.ndarray) -> np.ndarray:
        """Placement minimising the two-way mean error itself, from x (Nelder-Mead)."""
        simplex = x + np.vstack([np.zeros(3), _SIMPLEX_M * np.eye(3)])
        res = minimize(
            self.error,
            x,
            method="Nelder-Mead",
            options={"initial_simplex": simplex, "xatol": _TOL_M, "fatol": 1e-10, "maxfev": 2000},
        )
        return res.x if res.fun <= self.error(x) else x


def _rigid(p: np.ndarray, q: np.ndarray) -> tuple[float, np.ndarray]:
    """(theta rad, t) minimising sum |R(theta) p + t - q|^2 (2-D Kabsch)."""
    pc, qc = p.mean(axis=0), q.mean(axis=0)
    h = (p - pc).T @ (q - qc)
    theta = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    return theta, qc - _rot(math.degrees(theta)) @ pc
