"""Polyline helpers: lengths, validation, simplification, short-stroke removal.

A polyline is an (N, 2) float64 array; units are whatever the caller uses (metres on the board).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from magnasketch.errors import UserError


def polyline_length(p: np.ndarray) -> float:
    """Length of one polyline (same unit as its coordinates)."""
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def total_length(strokes: Iterable[np.ndarray]) -> float:
    """Sum of polyline lengths."""
    return float(sum(polyline_length(s) for s in strokes))


def clean_strokes(
    strokes: Iterable[np.ndarray], what: str, max_abs: float = 1e9
) -> list[np.ndarray]:
    """Return float64 (N, 2) copies without repeated points; refuse NaN/inf/huge coordinates.

    Single points are kept as a zero-length two-point stroke (a dot). ``what`` names the input
    in error messages.
    """
    arrs = [np.asarray(s, dtype=np.float64).reshape(-1, 2) for s in strokes]
    arrs = [a for a in arrs if len(a)]
    if not arrs:
        return []
    allp = np.concatenate(arrs)
    if not np.isfinite(allp).all():
        raise UserError(
            f"{what} has coordinates that are not finite numbers (NaN or infinity): fix or remove them"
        )
    big = float(np.abs(allp).max())
    if big > max_abs:
        raise UserError(
            f"{what} has coordinates beyond {max_abs:g} (e.g. {big:.3g}): "
            "rescale the input to sensible units"
        )
    n = np.array([len(a) for a in arrs])
    first = np.zeros(len(allp), bool)
    first[np.cumsum(n) - n] = True
    keep = first.copy()
    keep[1:] |= np.any(allp[1:] != allp[:-1], axis=1)
    owner = np.repeat(np.arange(len(arrs)), n)
    kept = np.bincount(owner[keep], minlength=len(arrs))
    parts = np.split(allp[keep], np.cumsum(kept)[:-1])
    return [p if len(p) > 1 else np.vstack([p, p]) for p in parts]


def bbox(strokes: Sequence[np.ndarray]) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) over all strokes."""
    allp = np.concatenate(strokes)
    lo = allp.min(axis=0)
    hi = allp.max(axis=0)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def simplify(p: np.ndarray, tol: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: drop points closer than ``tol`` to the simplified line.

    Ends are always kept; a closed polyline stays closed.
    """
    n = len(p)
    if tol <= 0 or n < 3:
        return p
    keep = np.zeros(n, bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        seg = p[i + 1 : j]
        a, b = p[i], p[j]
        ab = b - a
        L = float(np.hypot(*ab))
        if L == 0.0:
            d = np.linalg.norm(seg - a, axis=1)
        else:
            d = np.abs(ab[0] * (seg[:, 1] - a[1]) - ab[1] * (seg[:, 0] - a[0])) / L
        k = int(np.argmax(d))
        if d[k] > tol:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return p[keep]


def drop_short(strokes: Sequence[np.ndarray], min_length: float) -> list[np.ndarray]:
    """Strokes at least ``min_length`` long (all of them when ``min_length`` <= 0)."""
    if min_length <= 0:
        return list(strokes)
    return [s for s in strokes if polyline_length(s) >= min_length]


def resample(p: np.ndarray, step: float) -> np.ndarray:
    """Points spaced ``step`` apart along the polyline (ends kept)."""
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0 or step <= 0:
        return p
    n = max(int(np.ceil(s[-1] / step)), 1)
    t = np.linspace(0.0, s[-1], n + 1)
    return np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])
