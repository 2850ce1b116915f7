"""Hatching: parallel lines filling a region (shapely geometry), for filled SVG shapes and the
filled regions of images.

Lines lie on one grid for the whole drawing (a line through the origin at ``angle_deg``, then
every ``spacing``), so the hatching of neighbouring shapes lines up; consecutive lines run in
opposite directions, and a line is joined to the next one where the step between them stays
inside the region, so a simple region is hatched in one zig-zag stroke.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiLineString
from shapely.geometry.base import BaseGeometry

MAX_LINES = 20_000  # per region: beyond this the spacing is too fine for the region


def hatch_lines(region: BaseGeometry, spacing: float, angle_deg: float) -> list[np.ndarray]:
    """Hatch lines (same units as ``region``) ``spacing`` apart at ``angle_deg`` (counter-
    clockwise from +x in the region's frame), cut to the region."""
    from magnasketch.drawing.clip import line_pieces

    if region.is_empty or not spacing > 0:
        return []
    rot = affinity.rotate(region, -angle_deg, origin=(0.0, 0.0))
    x0, y0, x1, y1 = rot.bounds
    k0, k1 = math.ceil(y0 / spacing), math.floor(y1 / spacing)
    if k1 < k0:
        return []
    if k1 - k0 > MAX_LINES:
        k1 = k0 + MAX_LINES
    ys = np.arange(k0, k1 + 1) * spacing
    grid = MultiLineString([[(x0 - 1.0, y), (x1 + 1.0, y)] for y in ys])
    cut = shapely.intersection(grid, rot)
    back = affinity.rotate(cut, angle_deg, origin=(0.0, 0.0))
    pieces = line_pieces(back) if back.geom_type != "MultiLineString" else [
        np.asarray(g.coords, float)[:, :2] for g in back.geoms if len(g.coords) >= 2
    ]
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    by_line: dict[int, list[np.ndarray]] = {}
    for p in pieces:
        k = round((-s * p[0, 0] + c * p[0, 1]) / spacing)  # which grid line this piece is on
        along = c * (p[-1, 0] - p[0, 0]) + s * (p[-1, 1] - p[0, 1])
        by_line.setdefault(k, []).append(p[::-1] if (along > 0) == (k % 2 == 1) else p)
    return _zigzag(by_line, region, spacing)


def _zigzag(by_line: dict[int, list[np.ndarray]], region: BaseGeometry,
            spacing: float) -> list[np.ndarray]:  # fmt: skip
    """Join each hatch line to the nearest free one on the next grid line when the step
    between them stays inside the region: one zig-zag stroke per run instead of a lift per
    line."""
    inside = region.buffer(1e-6 * spacing)
    shapely.prepare(inside)
    free = {k: list(v) for k, v in by_line.items()}
    out = []
    for k in sorted(free):
        while free[k]:
            chain = [free[k].pop(0)]
            kk = k
            while free.get(kk + 1):
                end = chain[-1][-1]
                j = min(range(len(free[kk + 1])),
                        key=lambda i: float(np.hypot(*(free[kk + 1][i][0] - end))))  # fmt: skip
                nxt = free[kk + 1][j]
                step = float(np.hypot(*(nxt[0] - end)))
                if step > 3 * spacing or not inside.covers(LineString([end, nxt[0]])):
                    break
                chain.append(free[kk + 1].pop(j))
                kk += 1
            out.append(np.vstack(chain))
    return out
