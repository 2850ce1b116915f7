"""Drop what the stylus cannot show: duplicates and detail finer than the ink width.

On the board (metres), after fitting and merging:

- a stroke whose whole extent is under the ink width draws a dot: it becomes one (a two-point
  stroke at its centre), or is dropped when another line passes within the ink width of it;
- where a stroke runs along a longer one (closer than half the ink width for more than three
  ink widths: a duplicate path, a shape drawn twice, overlapping outlines) that part is cut out;
  crossings are left alone (they share only a few points).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from magnasketch.drawing.geometry import polyline_length, resample, simplify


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
    ext = np.array([float(np.hypot(*np.ptp(s, axis=0))) if len(s) > 1 else 0.0
                    for s in out.strokes])  # fmt: skip
    small = np.flatnonzero((ext < ink) & (ext > 0))
    if len(small) == 0:
        return
    big = [s for s, e in zip(out.strokes, ext, strict=True) if e >= ink]
    tree = cKDTree(np.concatenate([resample(s, ink / 2) for s in big])) if big else None
    keep = np.ones(len(out.strokes), bool)
    for i in small:
        s = out.strokes[i]
        c = (s.min(axis=0) + s.max(axis=0)) / 2
        if tree is not None and tree.query(c, distance_upper_bound=ink)[0] <= ink:
            keep[i] = False
            out.tiny_dropped += 1
        else:
            out.strokes[i] = np.vstack([c, c])
            out.dots += 1
    out.strokes = [s for s, k in zip(out.strokes, keep, strict=True) if k]


def _overlaps(out: Simplified, ink: float) -> None:
    step = ink / 4
    strokes = out.strokes
    dense = [resample(s, step) if len(s) > 1 else s for s in strokes]
    n = np.array([len(d) for d in dense])
    owner = np.repeat(np.arange(len(dense)), n)
    pts = np.concatenate(dense)
    pairs = cKDTree(pts).query_pairs(ink / 2, output_type="ndarray")
    if len(pairs) == 0:
        return
    pairs = pairs[owner[pairs[:, 0]] != owner[pairs[:, 1]]]
    if len(pairs) == 0:
        return
    length = np.array([polyline_length(s) for s in strokes])
    # the longer stroke (then the earlier one) keeps the ink; the other loses the shared part
    a, b = owner[pairs[:, 0]], owner[pairs[:, 1]]
    a_wins = (length[a] > length[b]) | ((length[a] == length[b]) & (a < b))
    loser = np.where(a_wins, pairs[:, 1], pairs[:, 0])
    covered = np.zeros(len(pts), bool)
    covered[loser] = True
    start = np.cumsum(n) - n
    min_run = int(np.ceil(3 * ink / step))
    result: list[np.ndarray] = []
    for i, s in enumerate(strokes):
        c = covered[start[i] : start[i] + n[i]]
        if c.sum() < min_run:
            result.append(s)
            continue
        edges = np.flatnonzero(np.diff(np.r_[0, c.astype(np.int8), 0]))
        runs = [(r0, r1) for r0, r1 in zip(edges[::2], edges[1::2], strict=True)
                if r1 - r0 >= min_run]  # fmt: skip
        if not runs:
            result.append(s)
            continue
        d = dense[i]
        cut = np.zeros(len(d), bool)
        for r0, r1 in runs:
            cut[r0:r1] = True
            out.overlaps += 1
            out.overlap_m += polyline_length(d[r0:r1])
        keep_edges = np.flatnonzero(np.diff(np.r_[0, (~cut).astype(np.int8), 0]))
        for k0, k1 in zip(keep_edges[::2], keep_edges[1::2], strict=True):
            piece = d[max(k0 - 1, 0) : k1 + 1] if k0 > 0 else d[k0 : k1 + 1]
            if polyline_length(piece) >= ink / 2:
                result.append(simplify(piece, step / 8))
    out.strokes = result
