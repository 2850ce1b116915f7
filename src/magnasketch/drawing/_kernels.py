"""Numba kernels for stroke ordering (compiled once, cached on disk).

Strokes are described by their current start points ``A`` and end points ``B`` indexed by
position in the drawing order; reversing a block of positions reverses the order of those strokes
and the direction of each one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

OR_OPT_WINDOW = 1000  # Or-opt moves cost O(distance moved): keep them local in the order


@njit(cache=True)
def _d(ax: float, ay: float, bx: float, by: float) -> float:
    return np.sqrt((ax - bx) ** 2 + (ay - by) ** 2)


@njit(cache=True)
def greedy_order(starts: np.ndarray, ends: np.ndarray, p0: np.ndarray):  # pragma: no cover
    """Nearest-neighbour order with reversal: returns (order, flipped)."""
    n = starts.shape[0]
    used = np.zeros(n, np.bool_)
    order = np.empty(n, np.int64)
    flipped = np.zeros(n, np.bool_)
    cx, cy = p0[0], p0[1]
    for k in range(n):
        best = -1
        bd = np.inf
        bf = False
        for i in range(n):
            if used[i]:
                continue
            d1 = (starts[i, 0] - cx) ** 2 + (starts[i, 1] - cy) ** 2
            if d1 < bd:
                bd, best, bf = d1, i, False
            d2 = (ends[i, 0] - cx) ** 2 + (ends[i, 1] - cy) ** 2
            if d2 < bd:
                bd, best, bf = d2, i, True
        used[best] = True
        order[k] = best
        flipped[k] = bf
        if bf:
            cx, cy = starts[best, 0], starts[best, 1]
        else:
            cx, cy = ends[best, 0], ends[best, 1]
    return order, flipped


@njit(cache=True)
def _delta(A, B, p0, lo, hi, n):  # pragma: no cover
    if lo > 0:
        px, py = B[lo - 1, 0], B[lo - 1, 1]
    else:
        px, py = p0[0], p0[1]
    old = _d(px, py, A[lo, 0], A[lo, 1])
    new = _d(px, py, B[hi, 0], B[hi, 1])
    if hi < n - 1:
        old += _d(B[hi, 0], B[hi, 1], A[hi + 1, 0], A[hi + 1, 1])
        new += _d(A[lo, 0], A[lo, 1], A[hi + 1, 0], A[hi + 1, 1])
    return new - old


@njit(cache=True)
def _reverse(A, B, ids, flipped, pos, lo, hi):  # pragma: no cover
    i, j = lo, hi
    while i < j:
        for c in range(2):
            t = A[i, c]
            A[i, c] = B[j, c]
            B[j, c] = t
            t = B[i, c]
            B[i, c] = A[j, c]
            A[j, c] = t
        t2 = ids[i]
        ids[i] = ids[j]
        ids[j] = t2
        f = flipped[i]
        flipped[i] = not flipped[j]
        flipped[j] = not f
        pos[ids[i]] = i
        pos[ids[j]] = j
        i += 1
        j -= 1
    if i == j:
        for c in range(2):
            t = A[i, c]
            A[i, c] = B[i, c]
            B[i, c] = t
        flipped[i] = not flipped[i]


@njit(cache=True)
def or_delta(A, B, p0, n, i, L, j, rev):  # pragma: no cover
    """Change in pen-up travel from moving block [i, i+L) to just after position j
    (j = -1: to the front), drawn backwards when ``rev``."""
    e = i + L - 1
    if i > 0:
        px, py = B[i - 1, 0], B[i - 1, 1]
    else:
        px, py = p0[0], p0[1]
    old = _d(px, py, A[i, 0], A[i, 1])
    new = 0.0
    if e + 1 < n:
        old += _d(B[e, 0], B[e, 1], A[e + 1, 0], A[e + 1, 1])
        new += _d(px, py, A[e + 1, 0], A[e + 1, 1])
    if rev:
        sx, sy, ex, ey = B[e, 0], B[e, 1], A[i, 0], A[i, 1]
    else:
        sx, sy, ex, ey = A[i, 0], A[i, 1], B[e, 0], B[e, 1]
    if j >= 0:
        qx, qy = B[j, 0], B[j, 1]
    else:
        qx, qy = p0[0], p0[1]
    new += _d(qx, qy, sx, sy)
    if j + 1 < n:
        old += _d(qx, qy, A[j + 1, 0], A[j + 1, 1])
        new += _d(ex, ey, A[j + 1, 0], A[j + 1, 1])
    return new - old


@njit(cache=True)
def or_apply(A, B, ids, flipped, pos, i, L, j, rev):  # pragma: no cover
    """Move block [i, i+L) to just after position j (outside the block), as three reversals."""
    e = i + L - 1
    if j > e:
        _reverse(A, B, ids, flipped, pos, i, j)
        _reverse(A, B, ids, flipped, pos, i, j - L)
        if not rev:
            _reverse(A, B, ids, flipped, pos, j - L + 1, j)
    else:
        _reverse(A, B, ids, flipped, pos, j + 1, e)
        _reverse(A, B, ids, flipped, pos, j + L + 1, e)
        if not rev:
            _reverse(A, B, ids, flipped, pos, j + 1, j + L)


@njit(cache=True)
def _or_opt_at(A, B, ids, flipped, pos, p0, cand, i, n):  # pragma: no cover
    m = cand.shape[1]
    for L in range(1, 4):
        e = i + L - 1
        if e >= n:
            break
        for side in range(2):
            s = ids[i] if side == 0 else ids[e]
            for k in range(m):
                c = cand[s, k]
                if c < 0:
                    continue
                pc = pos[c]
                for jj in range(2):
                    j = pc - jj
                    if (j >= i - 1 and j <= e) or abs(j - i) > OR_OPT_WINDOW:
                        continue
                    for r in range(2):
                        if or_delta(A, B, p0, n, i, L, j, r == 1) < -1e-12:
                            or_apply(A, B, ids, flipped, pos, i, L, j, r == 1)
                            return True
    return False


@njit(cache=True)
def two_opt(A, B, ids, flipped, p0, cand, cand0, max_passes):  # pragma: no cover
    """Improve an order in place: 2-opt block reversals and Or-opt moves (a run of 1-3
    strokes moved elsewhere, either way round) between spatial neighbours.

    ``cand[s]`` lists stroke ids near stroke ``s`` (-1 = none), ``cand0`` those near ``p0``.
    Returns the number of passes made.
    """
    n = A.shape[0]
    pos = np.empty(n, np.int64)
    for p in range(n):
        pos[ids[p]] = p
    los = np.empty(4, np.int64)
    his = np.empty(4, np.int64)
    passes = 0
    improved = True
    while improved and passes < max_passes:
        improved = False
        passes += 1
        for i in range(n):
            m = cand.shape[1]
            total = m + (cand0.shape[0] if i == 0 else 0)
            for k in range(total):
                c = cand[ids[i], k] if k < m else cand0[k - m]
                if c < 0:
                    continue
                j = pos[c]
                los[0], los[1], los[2], los[3] = i, i + 1, j, j + 1
                his[0], his[1], his[2], his[3] = i - 1, i, j - 1, j
                done = False
                for a in range(4):
                    lo = los[a]
                    if done or lo < 0 or lo >= n:
                        continue
                    for b in range(4):
                        hi = his[b]
                        if hi < lo or hi >= n:
                            continue
                        if _delta(A, B, p0, lo, hi, n) < -1e-12:
                            _reverse(A, B, ids, flipped, pos, lo, hi)
                            improved = True
                            done = True
                            break
            if _or_opt_at(A, B, ids, flipped, pos, p0, cand, i, n):
                improved = True
    return passes
