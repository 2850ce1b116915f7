"""The fill policy: from painted SVG items to the lines the stylus draws (page px, y down).

- A shape with a visible stroke draws its stroke's centreline, once (a fill under it adds
  nothing: one line is what the stylus can draw of it).
- A fill-only shape draws its outline, except where that outline lies under another shape's
  stroke (within the larger of the widest stroke and the ink width): OpenMoji's colour layer
  under its line layer is drawn once.
- ``hatch_px`` > 0: filled shapes are also hatched, lines ``hatch_px`` apart at
  ``hatch_angle_deg`` (counter-clockwise on the board).
- ``occlude``: hidden-line removal; what a later filled shape covers of earlier ones is not
  drawn (the filled area hides; strokes do not), as vpype's occult and AxiDraw's hidden-line
  removal do.
- Every line is cut at its item's clip region (viewports and clip paths).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from magnasketch.drawing.clip import Regions, clip_lines, fill_region, subtract_lines
from magnasketch.drawing.hatch import hatch_lines


@dataclass(frozen=True)
class FillOptions:
    """How fills are drawn; lengths in page px (the caller converts from board metres)."""

    hatch_px: float = 0.0
    hatch_angle_deg: float = 45.0
    occlude: bool = False
    ink_px: float = 0.0


@dataclass
class FillResult:
    """The lines to draw and what the policy did, for the notes."""

    lines: list[np.ndarray]
    clipped: int = 0  # items cut by a clip region
    clipped_away: int = 0  # items entirely outside their clip region
    hatched: int = 0
    occluded: int = 0  # items partly or wholly hidden by later fills
    counts: dict[str, int] = field(default_factory=dict)


def _closed(ln: np.ndarray) -> np.ndarray:
    """The outline of a fill: an open subpath closed, unless it encloses no area (a line)."""
    if len(ln) < 3 or np.array_equal(ln[0], ln[-1]):
        return ln
    x, y = ln[:, 0] - ln[0, 0], ln[:, 1] - ln[0, 1]
    area = 0.5 * abs(float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1])))
    ext = float(np.ptp(ln, axis=0).max())
    return np.vstack([ln, ln[:1]]) if area > 1e-6 * ext * ext else ln


def _length(lines: list[np.ndarray]) -> float:
    return float(sum(np.hypot(*np.diff(a, axis=0).T).sum() for a in lines if len(a) > 1))


def resolve(walker, opts: FillOptions) -> FillResult:  # noqa: ANN001  (svg_walk.Walker)
    """Apply the policy of the module docstring to ``walker.items`` (paint order kept)."""
    from magnasketch.drawing.svg import drop_covered

    items = walker.items
    regions = Regions(walker, items)
    res = FillResult([])
    need_poly = opts.hatch_px > 0 or opts.occlude
    drawn: list[list[np.ndarray]] = []
    polys: list[BaseGeometry | None] = []
    inside = _inside_rects(items, regions)
    for it, ok in zip(items, inside, strict=True):
        region, rect = (None, None) if ok else regions.region(it.clips)
        if it.stroked:
            lines = it.lines
        else:
            lines = [_closed(ln) for ln in it.lines]
        cut = clip_lines(lines, region, rect)
        if region is not None and (len(cut) != len(lines) or any(a is not b for a, b in zip(cut, lines, strict=False))):
            res.clipped += 1
            if not cut:
                res.clipped_away += 1
        poly = None
        if need_poly and it.filled:
            poly = fill_region(it.lines, it.fill_rule)
            if region is not None:
                poly = poly.intersection(region)
            if opts.hatch_px > 0 and not poly.is_empty:
                h = hatch_lines(poly, opts.hatch_px, -opts.hatch_angle_deg)  # page y is down
                if h:
                    res.hatched += 1
                    cut = cut + h
        drawn.append(cut)
        polys.append(poly if poly is not None and not poly.is_empty else None)
    if opts.occlude:
        _occlude(drawn, polys, res)
    strokes = [ln for it, d in zip(items, drawn, strict=True) if it.stroked for ln in d]
    fills = [ln for it, d in zip(items, drawn, strict=True) if not it.stroked for ln in d]
    if strokes and fills:
        widest = max((it.stroke_px for it in items if it.stroked), default=0.0)
        fills = drop_covered(fills, strokes, max(widest, opts.ink_px))
    res.lines = [ln for it, d in zip(items, drawn, strict=True) if it.stroked for ln in d] + fills
    return res


def _inside_rects(items, regions: Regions) -> np.ndarray:  # noqa: ANN001
    """Per item: True when its clip region is a rectangle holding all of it (nothing to cut)."""
    out = np.zeros(len(items), bool)
    by: dict[tuple[int, ...], list[int]] = {}
    for i, it in enumerate(items):
        by.setdefault(it.clips, []).append(i)
    for clips, idx in by.items():
        region, rect = regions.region(clips)
        if region is None:
            out[idx] = True
            continue
        if rect is None:
            continue
        bb = np.array([items[i].bbox for i in idx])
        lo, lo_y, hi, hi_y = bb.T
        ok = (lo >= rect[0]) & (lo_y >= rect[1]) & (hi <= rect[2]) & (hi_y <= rect[3])
        out[np.asarray(idx)[ok]] = True
    return out


def _occlude(drawn: list[list[np.ndarray]], polys: list[BaseGeometry | None],
             res: FillResult) -> None:  # fmt: skip
    """Remove from each item's lines what the fills of later items cover (in place)."""
    idx = [i for i, p in enumerate(polys) if p is not None]
    if not idx:
        return
    tree = shapely.STRtree([polys[i] for i in idx])
    for i, lines in enumerate(drawn):
        if not lines:
            continue
        allp = np.concatenate(lines)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        hits = [idx[j] for j in tree.query(shapely.box(lo[0], lo[1], hi[0], hi[1]))]
        above = [polys[j] for j in hits if j > i]
        if not above:
            continue
        before = _length(lines)
        kept = subtract_lines(lines, shapely.union_all(above))
        if _length(kept) < before - 1e-9 * max(before, 1.0):
            res.occluded += 1
        drawn[i] = kept
