"""Raster line art or text (PNG, JPEG) to strokes: threshold, skeleton, skeleton graph.

Ink is the darker class of an Otsu threshold (or the given grey level); when the threshold is
automatic and more than half the image would be ink, the image is taken as light ink on a dark
background. Transparent pixels count as background. Output strokes are in pixels, y down.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from magnasketch.errors import UserError

MAX_PIXELS = 40_000_000


def load_grey(path: Path) -> np.ndarray:
    """Grey levels 0..255 (float), transparent areas composited onto white."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            if im.width * im.height > MAX_PIXELS:
                raise UserError(
                    f"{path} is {im.width} x {im.height} pixels, over {MAX_PIXELS // 1_000_000} MP: "
                    "downscale it first"
                )
            im.load()
            im = ImageOps.exif_transpose(im)  # phone photos: apply the stored orientation
            if im.mode in ("I", "I;16", "I;16B", "I;16L", "F"):  # 16-bit / float grey
                a = np.asarray(im, dtype=np.float64)
                lo, hi = float(a.min()), float(a.max())
                return (a - lo) * (255.0 / (hi - lo)) if hi > lo else np.full(a.shape, 255.0)
            rgba = np.asarray(im.convert("RGBA"), dtype=np.float64)
    except UserError:
        raise
    except (
        UnidentifiedImageError,
        OSError,
        SyntaxError,
        ValueError,
        Image.DecompressionBombError,
    ) as e:
        raise UserError(
            f"cannot read image {path} ({e}): the file is damaged or not a PNG/JPEG"
        ) from None
    grey = rgba[..., :3] @ np.array([0.299, 0.587, 0.114])
    a = rgba[..., 3] / 255.0
    return grey * a + 255.0 * (1.0 - a)


def ink_mask(grey: np.ndarray, threshold: float, invert: bool, what: str) -> np.ndarray:
    """Boolean ink mask; ``threshold`` < 0 means automatic (Otsu)."""
    from skimage.filters import threshold_otsu

    if grey.size == 0:
        raise UserError(f"{what} has no pixels")
    lo, hi = float(grey.min()), float(grey.max())
    if threshold < 0:
        if hi - lo < 8.0:
            kind = "black" if hi < 128 else "white" if lo > 127 else "one flat grey"
            raise UserError(
                f"{what} is blank ({kind} everywhere): no strokes to find; give an image of dark "
                "lines on a light background"
            )
        t = float(threshold_otsu(grey))
        ink = grey <= t
        if ink.mean() > 0.5 and not invert:
            ink = ~ink
        elif invert:
            ink = ~ink
    else:
        ink = grey < threshold
        if invert:
            ink = ~ink
    if not ink.any() or ink.all():
        raise UserError(
            f"{what}: threshold {threshold:g} leaves {'no' if not ink.any() else 'only'} ink: "
            "choose another --threshold (0..255) or leave it automatic"
        )
    return ink


def image_strokes(
    path: Path,
    threshold: float = -1.0,
    invert: bool = False,
    method: str = "zhang",
    spur_px: float = -1.0,
    min_blob_px: int = 4,
    smooth_px: float = 0.7,
) -> list[np.ndarray]:
    """Strokes (pixels, y down) of an image file; UserError if it holds no strokes."""
    return mask_strokes(
        ink_mask(load_grey(path), threshold, invert, str(path)),
        method,
        spur_px,
        min_blob_px,
        smooth_px,
        str(path),
    )


def mask_strokes(
    ink: np.ndarray,
    method: str = "zhang",
    spur_px: float = -1.0,
    min_blob_px: int = 4,
    smooth_px: float = 0.7,
    what: str = "image",
) -> list[np.ndarray]:
    """Strokes (pixels, y down) along the skeleton of an ink mask."""
    from scipy import ndimage
    from skimage.morphology import remove_small_objects, skeletonize

    from magnasketch.drawing.geometry import simplify
    from magnasketch.drawing.skelgraph import skeleton_strokes

    if method not in ("zhang", "lee"):
        raise UserError(f"unknown skeleton method {method!r}: use zhang or lee")
    if min_blob_px > 1:
        ink = remove_small_objects(ink, max_size=min_blob_px - 1)
    if not ink.any():
        raise UserError(f"{what} has only specks smaller than {min_blob_px} pixels: no strokes")
    skel = skeletonize(ink, method=method)
    dist = ndimage.distance_transform_edt(ink)
    width = 2.0 * float(np.median(dist[skel])) if skel.any() else 1.0
    if spur_px < 0:
        spur_px = 1.5 * width
    strokes = skeleton_strokes(skel, spur_px, junction_px=width)
    if not strokes:
        raise UserError(f"{what}: no strokes found in the ink")
    return [simplify(s, smooth_px) for s in strokes]
