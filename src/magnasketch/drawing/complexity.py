"""Drop what the stylus cannot show: duplicates and detail finer than the ink width.

On the board (metres), after fitting and merging:

- a stroke whose whole extent is under the ink width draws a dot: it becomes one (a two-point
  stroke at its centre), or is dropped when another line passes within the ink width of it;
- where a stroke runs along a longer one (closer than half the ink width for more than five
  ink widths: a duplicate path, a shape drawn twice, overlapping outlines) that part is cut out;
  crossings are left alone (lines crossing at over 12 degrees share less). Strokes are sampled every half ink
  width and each sample looks at its 8 nearest neighbours (a k-d tree), so the cost stays
  linear in the length of ink even where lines pile up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from magnasketch.drawing.geometry import polyline_length

MIN_RUN_INKS = 5  # an overlap runs along another line for at least this many ink widths


@dataclass
class Simplified:
    """The strokes left and what was removed (lengths in metres)."""

    strokes: list[np.ndarray]
    dots: int = 0  # tiny strokes turned into dots
    tiny_dropped: int = 0  # tiny strokes under other lines
    overlaps: int = 0  # overlapping pieces cut out
    overlap_m: float = 0.0

    def note(self, ink_m: float) -> str | None:
        """One line for the user, None when nothing changed."""
        parts = []
        if self.overlaps:
            parts.append(
                f"{self.overlaps} piece(s) that overlap other lines cut out "
                f"({self.overlap_m * 1e3:.0f} mm of ink drawn once instead of twice)"
            )
        if self.tiny_dropped or self.dots:
            parts.append(
                f"{self.tiny_dropped + self.dots} stroke(s) smaller than the {ink_m * 1e3:g} mm "
                f"ink line ({self.dots} drawn as dots, {self.tiny_dropped} under other lines)"
            )
        if not parts:
            return None
        return "simplified: " + "; ".join(parts) + " (--keep-detail draws them as given)"


def simplify_detail(strokes: Sequence[np.ndarray], ink_m: float) -> Simplified:
    """Apply the module docstring's rules; ``ink_m``: the width of the stylus line (m)."""
    out = Simplified(list(strokes))
    if ink_m <= 0 or not strokes:
        return out
    _tiny(out, ink_m)
    _overlaps(out, ink_m)
    return out


def _tiny(out: Simplified, ink: float) -> None:
    lens = np.array([len(s) for s in out.strokes])
    allp = np.concatenate(out.strokes)
    first = np.cumsum(lens) - lens
    span = np.maximum.reduceat(allp, first) - np.minimum.reduceat(allp, first)
    ext = np.hypot(span[:, 0], span[:, 1])
    small = np.flatnonzero((ext < ink) & (ext > 0))
    if len(small) == 0:
        return
    lo = np.minimum.reduceat(allp, first)
    centre = lo + span / 2
    big = [s for s, e in zip(out.strokes, ext, strict=True) if e >= ink]
    near = np.zeros(len(small), bool)
    if big:
        near = cKDTree(_dense(big, ink / 2)[0]).query(centre[small], distance_upper_bound=ink)[0] <= ink
    keep = np.ones(len(out.strokes), bool)
    keep[small[near]] = False
    for i in small[~near]:
        out.strokes[i] = np.vstack([centre[i], centre[i]])
    out.tiny_dropped += int(near.sum())
    out.dots += int((~near).sum())
    out.strokes = [s for s, k in zip(out.strokes, keep, strict=True) if k]


def _lengths(strokes: Sequence[np.ndarray]) -> np.ndarray:
    """Length of each stroke, all at once."""
    lens = np.array([len(s) for s in strokes])
    P = np.concatenate(strokes)
    seg = np.zeros(len(P))
    seg[1:] = np.hypot(*(P[1:] - P[:-1]).T)
    seg[np.cumsum(lens)[:-1]] = 0.0  # no segment between one stroke and the next
    return np.add.reduceat(seg, np.cumsum(lens) - lens)


def _dense(strokes: Sequence[np.ndarray], step: float) -> tuple[np.ndarray, ...]:
    """All strokes resampled at once so no gap exceeds ``step``: (points, owner stroke,
    is-an-original-vertex), in stroke order."""
    lens = np.array([len(s) for s in strokes])
    P = np.concatenate(strokes)
    own_v = np.repeat(np.arange(len(strokes)), lens)
    d = np.zeros_like(P)
    d[:-1] = P[1:] - P[:-1]
    valid = np.zeros(len(P), bool)
    valid[:-1] = own_v[1:] == own_v[:-1]
    n = np.where(valid, np.maximum(1, np.ceil(np.hypot(d[:, 0], d[:, 1]) / step)), 1).astype(np.int64)
    base = np.repeat(np.arange(len(P)), n)
    k = np.arange(len(base)) - np.repeat(np.cumsum(n) - n, n)
    t = (k / n[base])[:, None]
    return P[base] + d[base] * t, own_v[base], k == 0


def _overlaps(out: Simplified, ink: float) -> None:
    step = ink / 2
    strokes = out.strokes
    pts, owner, vertex = _dense(strokes, step)
    length = _lengths(strokes)
    # the longer stroke (then the earlier one) keeps the ink; the other loses the shared part
    rank = np.empty(len(strokes), np.int64)
    rank[np.lexsort((np.arange(len(strokes)), -length))] = np.arange(len(strokes))
    k = min(8, len(pts))
    dist, nb = cKDTree(pts).query(pts, k=k, distance_upper_bound=ink / 2)
    ok = np.isfinite(dist)
    nbo = owner[np.where(ok, nb, 0)]
    beaten = ok & (nbo != owner[:, None]) & (rank[nbo] < rank[owner][:, None])
    covered = beaten.any(axis=1)
    if not covered.any():
        return
    # runs of covered points within one stroke, at least three ink widths long
    brk = np.r_[True, (covered[1:] != covered[:-1]) | (owner[1:] != owner[:-1])]
    starts = np.flatnonzero(brk)
    ends = np.r_[starts[1:], len(pts)]
    long_run = covered[starts] & (ends - starts >= int(np.ceil(MIN_RUN_INKS * ink / step)) + 1)
    if not long_run.any():
        return
    cut = np.zeros(len(pts), bool)
    for r0, r1 in zip(starts[long_run], ends[long_run], strict=True):
        cut[r0:r1] = True
    seg = np.hypot(*np.diff(pts, axis=0).T)
    inside = cut[1:] & cut[:-1] & (owner[1:] == owner[:-1])
    out.overlaps = int(long_run.sum())
    out.overlap_m = float(seg[inside].sum())
    hit = np.unique(owner[cut])
    first = np.searchsorted(owner, np.arange(len(strokes)))
    last = np.r_[first[1:], len(pts)]
    gone = set(hit.tolist())
    result = [s for i, s in enumerate(strokes) if i not in gone]
    for i in hit:
        lo, hi = first[i], last[i]
        keep = ~cut[lo:hi]
        edges = np.flatnonzero(np.diff(np.r_[0, keep.astype(np.int8), 0]))
        for k0, k1 in zip(edges[::2], edges[1::2], strict=True):
            j0, j1 = lo + max(k0 - 1, 0), lo + min(k1 + 1, hi - lo)  # reach into the cut
            sel = vertex[j0:j1].copy()
            sel[0] = sel[-1] = True
            piece = pts[j0:j1][sel]
            if polyline_length(piece) >= ink / 2:
                result.append(piece)
    out.strokes = result
