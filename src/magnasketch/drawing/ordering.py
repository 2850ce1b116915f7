"""Merge strokes whose ends meet and order them to minimise pen-up travel.

Ordering: greedy nearest neighbour from the start point (each stroke may be drawn backwards),
then 2-opt block reversals restricted to spatial neighbours (k-d tree candidate lists), the
standard neighbour-list 2-opt of TSP heuristics, open path from the start point. Over 2,000
strokes the passes stop once one gains under 1 % of the pen-up travel (each pass then costs
about 0.1 s per 10,000 strokes).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from magnasketch.errors import UserError

_CANDIDATES_PER_END = 8
_DENSE_GREEDY_MAX = 20_000  # above this the O(n^2) kernel gets slow: use a k-d tree
_CONVERGE_OVER = 2_000  # with more strokes, 2-opt stops once a pass gains under _CONVERGE_GAIN
_CONVERGE_GAIN = 0.01  # of the pen-up travel (each pass costs O(n) reversals of long blocks)


def merge_strokes(strokes: Sequence[np.ndarray], tol: float) -> list[np.ndarray]:
    """Join strokes whose end points are within ``tol`` of each other (reversing as needed).

    Closest pairs of ends are joined first; each end joins at most one other end. The joint is
    written once (the first stroke's end point). Closed chains stay closed.
    """
    n = len(strokes)
    if n < 2 or tol <= 0:
        return list(strokes)
    ends = np.empty((2 * n, 2))
    for i, s in enumerate(strokes):
        ends[2 * i] = s[0]
        ends[2 * i + 1] = s[-1]
    from scipy.spatial import cKDTree  # here: scipy loads only for inputs with several strokes

    pairs = cKDTree(ends).query_pairs(tol, output_type="ndarray")
    if len(pairs) == 0:
        return list(strokes)
    pairs = pairs[pairs[:, 0] // 2 != pairs[:, 1] // 2]
    dist = np.linalg.norm(ends[pairs[:, 0]] - ends[pairs[:, 1]], axis=1)
    link = np.full(2 * n, -1, np.int64)
    for a, b in pairs[np.argsort(dist, kind="stable")]:
        if link[a] < 0 and link[b] < 0:
            link[a] = b
            link[b] = a
    out: list[np.ndarray] = []
    seen = np.zeros(n, bool)

    def walk(first_end: int) -> np.ndarray:
        # first_end is the end where the chain starts; draw each stroke away from it
        parts = []
        e = first_end
        while True:
            s = e // 2
            seen[s] = True
            part = strokes[s] if e % 2 == 0 else strokes[s][::-1]
            parts.append(part if not parts else part[1:])
            other = e ^ 1
            nxt = link[other]
            if nxt < 0 or seen[nxt // 2]:
                break
            e = nxt
        return np.concatenate(parts) if len(parts) > 1 else parts[0]

    for e in range(2 * n):
        if not seen[e // 2] and link[e] < 0:
            out.append(walk(e))
    for s in range(n):
        if not seen[s]:
            out.append(walk(2 * s))  # what remains are closed chains
    return out


def _candidates(
    starts: np.ndarray, ends: np.ndarray, p0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    n = len(starts)
    k = min(_CANDIDATES_PER_END + 1, 2 * n)
    from scipy.spatial import cKDTree

    pts = np.concatenate([starts, ends])
    tree = cKDTree(pts)
    _, i_s = tree.query(starts, k=k)
    _, i_e = tree.query(ends, k=k)
    idx = np.concatenate([np.atleast_2d(i_s), np.atleast_2d(i_e)], axis=1) % n
    own = np.arange(n)[:, None]
    idx = np.where(idx == own, -1, idx)
    _, i0 = tree.query(p0, k=k)
    return np.ascontiguousarray(idx, dtype=np.int64), np.atleast_1d(i0).astype(np.int64) % n


def _greedy_kdtree(
    starts: np.ndarray, ends: np.ndarray, p0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-neighbour order with reversal using a k-d tree (for many strokes)."""
    from scipy.spatial import cKDTree

    n = len(starts)
    tree = cKDTree(np.concatenate([starts, ends]))
    used = np.zeros(n, bool)
    order = np.empty(n, np.int64)
    flipped = np.zeros(n, bool)
    cur = p0
    for k in range(n):
        kq = 8
        while True:
            _, idx = tree.query(cur, k=min(kq, 2 * n))
            idx = np.atleast_1d(idx)
            free = idx[~used[idx % n]]
            if len(free):
                hit = int(free[0])
                break
            kq *= 4
        s, f = hit % n, hit >= n
        used[s] = True
        order[k], flipped[k] = s, f
        cur = starts[s] if f else ends[s]
    return order, flipped


def order_strokes(
    strokes: Sequence[np.ndarray],
    start: tuple[float, float] | np.ndarray = (0.0, 0.0),
    method: str = "2opt",
    max_passes: int = 50,
) -> list[np.ndarray]:
    """Reorder (and reverse) strokes to shorten pen-up travel from ``start`` (same units).

    ``method``: '2opt' (greedy then 2-opt), 'greedy' (nearest neighbour only) or 'none'.
    """
    if method not in ("2opt", "greedy", "none"):
        raise UserError(f"unknown stroke ordering {method!r}: use 2opt, greedy or none")
    if method == "none" or len(strokes) < 2:
        return list(strokes)
    from magnasketch.drawing import _kernels

    p0 = np.asarray(start, dtype=np.float64).reshape(2)
    starts = np.array([s[0] for s in strokes])
    ends = np.array([s[-1] for s in strokes])
    if len(strokes) <= _DENSE_GREEDY_MAX:
        order, flipped = _kernels.greedy_order(starts, ends, p0)
    else:
        order, flipped = _greedy_kdtree(starts, ends, p0)
    if method == "2opt":
        A = np.where(flipped[:, None], ends[order], starts[order])
        B = np.where(flipped[:, None], starts[order], ends[order])
        cand, cand0 = _candidates(starts, ends, p0)
        if len(strokes) <= _CONVERGE_OVER:
            _kernels.two_opt(A, B, order, flipped, p0, cand, cand0, max_passes)
        else:
            up = float(np.hypot(*(A[1:] - B[:-1]).T).sum())
            for _ in range(max_passes):
                _kernels.two_opt(A, B, order, flipped, p0, cand, cand0, 1)
                new = float(np.hypot(*(A[1:] - B[:-1]).T).sum())
                if up - new < _CONVERGE_GAIN * up:
                    break
                up = new
    return [strokes[i][::-1] if f else strokes[i] for i, f in zip(order, flipped, strict=True)]


def pen_up_length(strokes: Sequence[np.ndarray], start: Sequence[float] | None = None) -> float:
    """Travel between strokes (and from ``start`` to the first stroke when given)."""
    total = 0.0
    if start is not None and strokes:
        total += float(np.linalg.norm(strokes[0][0] - np.asarray(start, float)))
    for a, b in zip(strokes, strokes[1:], strict=False):
        total += float(np.linalg.norm(b[0] - a[-1]))
    return total
