"""Clip regions (shapely geometry, page px) and cutting polylines at their boundaries.

A region is the intersection of an item's scopes (:class:`svg_walk.Scope`): viewport rectangles
and ``<clipPath>`` shapes, each filled by its clip rule (nonzero or evenodd), in user space or
in the clipped element's bounding box (``clipPathUnits="objectBoundingBox"``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, Polygon
from shapely.geometry.base import BaseGeometry

from magnasketch.drawing import svg_style as sty


def _polygonal(g: BaseGeometry) -> BaseGeometry:
    """The area parts of ``g`` (made valid), an empty polygon if none."""
    g = shapely.make_valid(g)
    if g.geom_type in ("Polygon", "MultiPolygon"):
        return g
    parts = [p for p in getattr(g, "geoms", []) if p.geom_type in ("Polygon", "MultiPolygon")]
    return shapely.union_all(parts) if parts else Polygon()


def _signed_area(r: np.ndarray) -> float:
    x, y = r[:, 0], r[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def fill_region(rings: Sequence[np.ndarray], rule: str) -> BaseGeometry:
    """The area a set of subpaths fills (each implicitly closed) by the SVG ``rule``."""
    rings = [r for r in rings if len(r) >= 3 and np.isfinite(r).all()]
    if not rings:
        return Polygon()
    if len(rings) == 1:
        return _polygonal(Polygon(rings[0]))
    closed = [r if np.array_equal(r[0], r[-1]) else np.vstack([r, r[:1]]) for r in rings]
    edges = shapely.get_parts(shapely.union_all([LineString(r) for r in closed]))
    faces = list(shapely.get_parts(shapely.polygonize(edges)))
    if not faces:
        return Polygon()
    pts = np.array([f.representative_point().coords[0] for f in faces])
    wind = np.zeros(len(faces), np.int64)
    for r in closed:
        inside = shapely.contains_xy(Polygon(r), pts[:, 0], pts[:, 1])
        wind += np.where(inside, 1 if _signed_area(r) > 0 else -1, 0)
    keep = (wind % 2 == 1) if rule == "evenodd" else (wind != 0)
    return shapely.union_all([f for f, k in zip(faces, keep, strict=True) if k]) if keep.any() else Polygon()


class Regions:
    """The clip region of each distinct tuple of scopes, computed once (page px)."""

    def __init__(self, walker, items) -> None:  # noqa: ANN001  (svg_walk.Walker, list[Item])
        self.walker = walker
        self.items = items
        self._scope: dict[int, BaseGeometry] = {}
        self._combo: dict[tuple[int, ...], tuple[BaseGeometry | None, tuple | None]] = {}

    def _bbox_matrix(self, k: int) -> np.ndarray:
        """objectBoundingBox units of scope ``k``: its element's geometry box in its user space."""
        inv = np.linalg.inv(self.walker.scopes[k].ctm)
        pts = [sty.apply(inv, ln) for it in self.items if k in it.clips for ln in it.lines]
        if not pts:
            return np.zeros((3, 3))
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        m = np.eye(3)
        m[0, 0], m[1, 1], m[0, 2], m[1, 2] = hi[0] - lo[0], hi[1] - lo[1], lo[0], lo[1]
        return m

    def scope(self, k: int) -> BaseGeometry:
        """The region of scope ``k`` alone."""
        if k in self._scope:
            return self._scope[k]
        s = self.walker.scopes[k]
        if s.rect is not None:
            x, y, w, h = s.rect
            ring = sty.apply(s.ctm, np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]]))
            g = _polygonal(Polygon(ring))
        else:
            extra = self._bbox_matrix(k) if s.bbox_units else np.eye(3)
            parts = [fill_region([sty.apply(s.ctm, r) for r in rings], rule)
                     for rings, rule in self.walker.clip_shapes(s, extra)]  # fmt: skip
            g = shapely.union_all(parts) if parts else Polygon()
        self._scope[k] = g
        return g

    def region(self, clips: tuple[int, ...]) -> tuple[BaseGeometry | None, tuple | None]:
        """(region, its bounds if it is an axis-aligned rectangle) for a tuple of scopes; the
        region is None when there is no clip."""
        if not clips:
            return None, None
        hit = self._combo.get(clips)
        if hit is not None:
            return hit
        g = self.scope(clips[0])
        for k in clips[1:]:
            g = g.intersection(self.scope(k))
        rect = None
        if not g.is_empty and g.geom_type == "Polygon":
            b = g.bounds
            if abs((b[2] - b[0]) * (b[3] - b[1]) - g.area) <= 1e-9 * max(g.area, 1e-300):
                rect = b
        shapely.prepare(g)
        self._combo[clips] = (g, rect)
        return g, rect


def line_pieces(g: BaseGeometry) -> list[np.ndarray]:
    """The polylines of a (multi)line geometry, pieces that meet end to end joined."""
    if g.is_empty:
        return []
    if g.geom_type not in ("LineString", "MultiLineString"):
        g = shapely.union_all([p for p in getattr(g, "geoms", [g])
                               if p.geom_type in ("LineString", "MultiLineString")])  # fmt: skip
        if g.is_empty:
            return []
    if g.geom_type == "MultiLineString":
        g = shapely.line_merge(g)
    geoms = getattr(g, "geoms", [g])
    return [np.asarray(p.coords, float)[:, :2] for p in geoms if len(p.coords) >= 2]


def clip_lines(
    lines: Sequence[np.ndarray], region: BaseGeometry | None, rect: tuple | None
) -> list[np.ndarray]:
    """``lines`` cut at the boundary of ``region``, keeping what is inside (all if None)."""
    if region is None:
        return list(lines)
    if region.is_empty:
        return []
    out: list[np.ndarray] = []
    for ln in lines:
        lo, hi = ln.min(axis=0), ln.max(axis=0)
        if rect is not None and lo[0] >= rect[0] and lo[1] >= rect[1] and hi[0] <= rect[2] and hi[1] <= rect[3]:
            out.append(ln)
            continue
        if len(ln) < 2 or not np.isfinite(ln).all():
            continue
        if rect is None and region.contains(shapely.box(lo[0], lo[1], hi[0], hi[1])):
            out.append(ln)
            continue
        out.extend(line_pieces(LineString(ln).intersection(region)))
    return out


def subtract_lines(lines: Sequence[np.ndarray], cover: BaseGeometry) -> list[np.ndarray]:
    """``lines`` without their parts inside ``cover``."""
    if cover.is_empty:
        return list(lines)
    ok = [ln for ln in lines if len(ln) >= 2]
    if not ok:
        return []
    return line_pieces(MultiLineString(ok).difference(cover))
