"""Images: line art versus filled regions, and page frames or ruler lines at the border.

Each connected blob of ink (8-connected) is classified:

- **border line**: it touches the image border, spans at least half the image and all of it lies
  along the edges of its bounding box (a straight line, or a rectangle: a page frame, a ruler,
  the dark edge of a scan). Dropped, unless ``drop_border`` is off.
- **filled region**: its widest part (the diameter of the largest disc inside it) is at least
  ``fill_width_px`` and at least twice the typical line width of the image's other blobs, and
  it is compact: its area is under ``fill_shape`` times that width squared (a silhouette; a
  long thick line is not). Drawn by its outline, holes included (a cat's eyes), optionally
  hatched, instead of a skeleton that would turn it into a stick figure.
- otherwise **line art**: drawn along its skeleton (:func:`raster.mask_strokes`).

Coordinates are pixels (x = column, y = row, y down).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from magnasketch.errors import UserError


@dataclass(frozen=True)
class RegionOptions:
    """How an image's blobs are drawn; lengths in image pixels (the caller converts)."""

    regions: bool = True
    fill_width_px: float = 4.0
    fill_shape: float = 3.0
    hatch_px: float = 0.0
    hatch_angle_deg: float = 45.0
    drop_border: bool = True


def _border_line(comp: np.ndarray, sl: tuple[slice, slice], shape: tuple[int, int],
                 width: float) -> bool:  # fmt: skip
    h, w = shape
    (r0, r1), (c0, c1) = (sl[0].start, sl[0].stop), (sl[1].start, sl[1].stop)
    if not (r0 == 0 or c0 == 0 or r1 == h or c1 == w):
        return False
    if max(r1 - r0, c1 - c0) < 0.5 * min(h, w):
        return False
    band = int(np.ceil(width)) + 2
    ys, xs = np.nonzero(comp)
    near = (ys < band) | (ys >= comp.shape[0] - band) | (xs < band) | (xs >= comp.shape[1] - band)
    return bool(near.mean() >= 0.95)


def _outline(comp: np.ndarray, sl: tuple[slice, slice], smooth_px: float) -> list[np.ndarray]:
    from skimage.measure import find_contours

    from magnasketch.drawing.geometry import simplify

    pad = np.pad(comp.astype(np.float64), 1)
    out = []
    for c in find_contours(pad, 0.5):
        xy = np.column_stack([c[:, 1] - 1 + sl[1].start, c[:, 0] - 1 + sl[0].start])
        if len(xy) >= 4:
            out.append(simplify(xy, max(smooth_px, 0.5)))
    return out


def image_lines(
    ink: np.ndarray,
    opts: RegionOptions,
    notes: list[str],
    method: str = "zhang",
    spur_px: float = -1.0,
    min_blob_px: int = 4,
    smooth_px: float = 0.7,
    what: str = "image",
    fills_out: list | None = None,
) -> list[np.ndarray]:
    """Strokes (px, y down) of an ink mask by the rules of the module docstring; ``notes`` gets
    a line for what was drawn by outline and what was dropped at the border; ``fills_out``, if
    given, the filled regions as shapely polygons (px), for hatching at a later scale."""
    from skimage.morphology import remove_small_objects

    from magnasketch.drawing.raster import mask_strokes

    if min_blob_px > 1:
        ink = remove_small_objects(ink, max_size=min_blob_px - 1)
    if not ink.any():
        raise UserError(f"{what} has only specks smaller than {min_blob_px} pixels: no strokes")
    if not (opts.regions or opts.drop_border):
        return mask_strokes(ink, method, spur_px, 1, smooth_px, what)
    lab, n = ndimage.label(ink, structure=np.ones((3, 3), bool))
    dist = ndimage.distance_transform_edt(np.pad(ink, 1))[1:-1, 1:-1]
    slices = ndimage.find_objects(lab)
    width = 2.0 * np.asarray(ndimage.maximum(dist, lab, np.arange(1, n + 1)), float).reshape(-1)
    area = np.bincount(lab.ravel(), minlength=n + 1)[1:].astype(float)
    kind = np.zeros(n, np.int8)  # 0 line art, 1 filled region, 2 border line
    for k, sl in enumerate(slices):
        if opts.drop_border and _border_line(lab[sl] == k + 1, sl, ink.shape, width[k]):
            kind[k] = 2
    if opts.regions:
        compact = (width >= opts.fill_width_px) & (area <= opts.fill_shape * width**2)
        lines = (kind == 0) & ~compact
        typical = float(np.median(width[lines])) if lines.any() else 0.0
        kind[(kind == 0) & compact & (width >= 2.0 * typical)] = 1
    out: list[np.ndarray] = []
    filled = np.flatnonzero(kind == 1)
    outline_pts = 0
    for k in filled:
        sl = slices[k]
        rings = _outline(lab[sl] == k + 1, sl, smooth_px)
        outline_pts += len(rings)
        out.extend(rings)
        if (opts.hatch_px > 0 or fills_out is not None) and rings:
            from magnasketch.drawing.clip import fill_region
            from magnasketch.drawing.hatch import hatch_lines

            poly = fill_region(rings, "evenodd")
            if fills_out is not None:
                fills_out.append(poly)
            if opts.hatch_px > 0:
                out.extend(hatch_lines(poly, opts.hatch_px, -opts.hatch_angle_deg))
    line_mask = np.isin(lab, np.flatnonzero(kind == 0) + 1)
    if line_mask.any():
        out.extend(mask_strokes(line_mask, method, spur_px, 1, smooth_px, what))
    if len(filled):
        how = " and hatched" if opts.hatch_px > 0 else ""
        notes.append(
            f"{len(filled)} filled region(s) of the image (much wider than the ink line) drawn by "
            f"their outline{how} instead of a skeleton (--no-fill-regions skeletonises them)"
        )
    dropped = int((kind == 2).sum())
    if dropped:
        notes.append(
            f"dropped {dropped} long straight line(s) touching the image border (a page frame "
            "or ruler; --keep-border-lines draws them)"
        )
    if not out:
        raise UserError(
            f"{what}: all its ink is frame or ruler lines at the border: nothing else to draw "
            "(--keep-border-lines draws them)"
        )
    return out
