"""Hatching: parallel lines filling a region (shapely geometry), for filled SVG shapes and the
filled regions of images.

Lines lie on one grid for the whole drawing (a line through the origin at ``angle_deg``, then
every ``spacing``), so the hatching of neighbouring shapes lines up; consecutive lines run in
opposite directions, so a region's hatching is one zig-zag of short pen-up moves.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import MultiLineString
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
    out = []
    for p in pieces:
        across = -s * p[0, 0] + c * p[0, 1]  # which grid line this piece is on
        k = round(across / spacing)
        along = c * (p[-1, 0] - p[0, 0]) + s * (p[-1, 1] - p[0, 1])
        out.append(p[::-1] if (along > 0) == (k % 2 == 1) else p)
    return out
