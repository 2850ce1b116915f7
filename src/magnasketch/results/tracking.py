"""Tracking errors of a flight: temporal (estimate minus commanded at the same row) and spatial
(distance from the estimate to the commanded path, in the board plane).

Two log formats are read:

- ours (:mod:`magnasketch.flightlog`): reference = ``sp_*``, estimate = ``est_*``, rows whose mode is
  ``draw`` (all rows if the log has no mode or no draw phase);
- the paper's ``x_estimate,y_estimate,z_estimate,x_error,y_error,z_error`` (one row per setpoint,
  error = estimate - commanded), so the reference is ``estimate - error``.

All positions are metres in the log's frame (board frame for ours, the Lighthouse frame for the
paper's; errors do not depend on the frame's origin).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.csvtable import read_numeric_csv
from magnasketch.errors import UserError
from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES, FlightLog, read_flight_log

PAPER_LOG_HEADER = ["x_estimate", "y_estimate", "z_estimate", "x_error", "y_error", "z_error"]
DRAW_MODE = MODES.index("draw")


@dataclass(frozen=True)
class TrackedPath:
    """Estimated and commanded positions of the scored rows of one flight.

    est, ref: (N, 3) m; run_start: (N,) bool, True where a new contiguous commanded run begins
    (the first row, and after each pen lift); t: (N,) s or None (the paper's logs have no time).
    """

    name: str
    fmt: str
    est: np.ndarray
    ref: np.ndarray
    run_start: np.ndarray
    t: np.ndarray | None = None
    selection: str = "all rows"

    def __len__(self) -> int:
        return len(self.est)

    def runs(self) -> list[np.ndarray]:
        """Row indices of each contiguous commanded run."""
        starts = np.flatnonzero(self.run_start)
        ends = np.append(starts[1:], len(self.est))
        return [np.arange(a, b) for a, b in zip(starts, ends, strict=True)]


def tracked_from_paper_array(data: np.ndarray, name: str = "log") -> TrackedPath:
    """From the paper's six columns (estimate, error = estimate - commanded), metres."""
    est = data[:, 0:3].copy()
    ref = est - data[:, 3:6]
    start = np.zeros(len(est), bool)
    start[0] = True
    return TrackedPath(name=name, fmt="paper", est=est, ref=ref, run_start=start)


def tracked_from_log(log: FlightLog, name: str = "log") -> TrackedPath:
    """From one of our logs: draw rows (all rows if none is marked draw), rows with NaN dropped."""
    mode = log.col("mode")
    rows = np.ones(len(mode), bool)
    selection = "all rows"
    if np.isfinite(mode).any() and (mode == DRAW_MODE).any():
        rows = mode == DRAW_MODE
        selection = "draw rows"
    est_all = log.cols("est_x", "est_y", "est_z")
    ref_all = log.reference()  # the intended position (ref_*), else the setpoint sent
    keep = rows & np.isfinite(est_all).all(1) & np.isfinite(ref_all).all(1)
    if not keep.any():
        raise UserError(
            f"flight log {name}: no row has both est_* and sp_* positions; was the flight logged?"
        )
    idx = np.flatnonzero(keep)
    start = np.ones(len(idx), bool)
    start[1:] = np.diff(idx) > 1  # a gap in the selected rows is a pen lift
    t = log.col("t")[idx]
    return TrackedPath(
        name=name,
        fmt="magnasketch",
        est=est_all[idx],
        ref=ref_all[idx],
        run_start=start,
        t=t if np.isfinite(t).all() else None,
        selection=selection,
    )


def load_tracked(path: str | Path) -> TrackedPath:
    """Read a flight log in either format (detected from its header)."""
    p = Path(path)
    if not p.is_file():
        raise UserError(f"flight log {p} not found: check the path")
    with open(p, encoding="utf-8-sig", errors="replace") as f:
        header = [c.strip() for c in f.readline().split(",")]
    if all(c in header for c in PAPER_LOG_HEADER):
        names, data = read_numeric_csv(p, what="flight log")
        idx = [names.index(c) for c in PAPER_LOG_HEADER]
        return tracked_from_paper_array(data[:, idx], name=p.name)
    if "est_x" in header and "sp_x" in header:
        return tracked_from_log(read_flight_log(p), name=p.name)
    raise UserError(
        f"flight log {p}: unrecognised columns {','.join(header[:8])}...; expected our log "
        f"({','.join(FLIGHTLOG_HEADER[:4])},...) or the paper's {','.join(PAPER_LOG_HEADER)}"
    )


def temporal_errors_m(tp: TrackedPath) -> np.ndarray:
    """(N, 3) estimate minus commanded position at the same row (m): lag counts as error."""
    return tp.est - tp.ref


def distance_to_segments_brute(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) exact distance from each of ``points`` (N, k) to the nearest segment ``a[i]``-``b[i]``
    (M, k), checking every pair (memory bounded by blocks of points). O(N M)."""
    points = np.asarray(points, float)
    if len(a) == 0:
        raise ValueError("no segments")
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    len2 = np.where(len2 > 0, len2, np.inf)  # a zero-length segment is its start point
    out = np.empty(len(points))
    block = max(1, 2_000_000 // max(len(a), 1))
    for i in range(0, len(points), block):
        p = points[i : i + block, None, :]
        ap = p - a[None]
        s = np.clip(np.einsum("nmk,mk->nm", ap, ab) / len2, 0.0, 1.0)
        d = ap - s[..., None] * ab[None]
        out[i : i + block] = np.sqrt(np.einsum("nmk,nmk->nm", d, d).min(axis=1))
    return out


def _pair_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    s = np.einsum("ij,ij->i", p - a, ab) / np.where(len2 > 0, len2, np.inf)
    d = p - (a + np.clip(s, 0.0, 1.0)[:, None] * ab)
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def distance_to_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) exact distance from each of ``points`` (N, k) to the nearest segment ``a[i]``-``b[i]``.

    A KD-tree over segment midpoints bounds the answer (the midpoint lies on its segment), then only
    segments whose midpoint is within that bound plus their half length are checked exactly. Falls
    back to :func:`distance_to_segments_brute` when that would not prune (long segments).
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, float)
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) == 0:
        raise ValueError("no segments")
    if len(points) * len(a) <= 200_000:
        return distance_to_segments_brute(points, a, b)
    mid = (a + b) / 2
    half = np.linalg.norm(b - a, axis=1) / 2
    tree = cKDTree(mid)
    ub, _ = tree.query(points)
    # segment i can be nearer than ub only if |p - mid_i| <= ub + half_i <= ub + max(half)
    cand = tree.query_ball_point(points, ub + half.max() + 1e-12)
    counts = np.fromiter((len(c) for c in cand), int, len(cand))
    if counts.sum() > 0.25 * len(points) * len(a):
        return distance_to_segments_brute(points, a, b)
    seg = np.fromiter((j for c in cand for j in c), int, int(counts.sum()))
    row = np.repeat(np.arange(len(points)), counts)
    d = _pair_distance(points[row], a[seg], b[seg])
    out = np.full(len(points), np.inf)
    np.minimum.at(out, row, d)
    return np.minimum(out, ub)


def distance_to_polylines(points: np.ndarray, polylines: list[np.ndarray]) -> np.ndarray:
    """(N,) distance from each point (N, k) to the nearest of several polylines (each (M, k))."""
    a, b = [], []
    for pl in polylines:
        pl = np.asarray(pl, float)
        if len(pl) == 1:
            pl = np.vstack([pl, pl])
        a.append(pl[:-1])
        b.append(pl[1:])
    if not a:
        raise ValueError("no polylines")
    return distance_to_segments(points, np.vstack(a), np.vstack(b))


def spatial_errors_m(tp: TrackedPath) -> np.ndarray:
    """(N,) xy distance (m) from each estimate to the commanded path (its runs as polylines)."""
    lines = [tp.ref[r, :2] for r in tp.runs()]
    return distance_to_polylines(tp.est[:, :2], lines)


def best_lag(tp: TrackedPath, max_rows: int = 150) -> tuple[int, float]:
    """(k, mean xy error m) for the shift of k rows (estimate behind the command) that minimises
    the mean xy distance between ``est[i + k]`` and ``ref[i]``: how much of the temporal error is
    plain lag. k = 0 when nothing is gained."""
    e, r = tp.est[:, :2], tp.ref[:, :2]
    best = (0, float(np.linalg.norm(e - r, axis=1).mean()))
    for k in range(1, min(max_rows, len(e) // 2) + 1):
        d = float(np.linalg.norm(e[k:] - r[: len(r) - k], axis=1).mean())
        if d < best[1]:
            best = (k, d)
    return best
