"""Screenshots of SVG files in headless chromium and their comparison with our strokes.

Each SVG is shown in an ``<img>`` scaled ``K`` times on a white page; our polylines (page px,
before fitting to the board) are drawn one pixel wide at the same scale. Both pictures are
reduced to the pixels to compare: the dark ink (strokes), or the edges between colours (fills
drawn by their outline).
"""

from __future__ import annotations

import base64
import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

K = 4  # screenshot pixels per SVG px


def screenshots(exe: str, files: list[Path], size: tuple[int, int]) -> dict[str, np.ndarray]:
    """RGB screenshot (H, W, 3) of each file at ``K`` x ``size`` px, one browser for all."""
    from results.cdp import Browser

    w, h = size[0] * K, size[1] * K
    out = {}
    b = Browser(exe, width=w + 40, height=h + 40)
    try:
        b.call("Page.enable")
        b.call("Emulation.setDeviceMetricsOverride",
               {"width": w, "height": h, "deviceScaleFactor": 1, "mobile": False})  # fmt: skip
        for f in files:
            html = (f'<html><body style="margin:0;background:#fff"><img id="i" src="{f.as_uri()}"'
                    f' width="{w}" height="{h}" style="display:block"></body></html>')  # fmt: skip
            page = f.with_suffix(".html")
            page.write_text(html)
            b.call("Page.navigate", {"url": page.as_uri()})
            b.wait_for("document.readyState === 'complete' && document.getElementById('i')"
                       " && document.getElementById('i').complete")  # fmt: skip
            r = b.call("Page.captureScreenshot",
                       {"format": "png", "clip": {"x": 0, "y": 0, "width": w, "height": h, "scale": 1}})  # fmt: skip
            out[f.name] = np.asarray(Image.open(io.BytesIO(base64.b64decode(r["data"]))).convert("RGB"))
            page.unlink()
    finally:
        b.close()
    return out


def browser_pixels(rgb: np.ndarray, mode: str) -> np.ndarray:
    """The pixels to compare: ``dark`` ink, or ``edges`` between differently coloured areas."""
    a = rgb.astype(int)
    if mode == "dark":
        return a.mean(axis=2) < 128
    dx = np.abs(np.diff(a, axis=1)).max(axis=2) > 60
    dy = np.abs(np.diff(a, axis=0)).max(axis=2) > 60
    e = np.zeros(a.shape[:2], bool)
    e[:, 1:] |= dx
    e[:, :-1] |= dx
    e[1:, :] |= dy
    e[:-1, :] |= dy
    return e


def ours_pixels(lines: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Our polylines (page px) drawn one screenshot pixel wide."""
    im = Image.new("L", (shape[1], shape[0]), 0)
    d = ImageDraw.Draw(im)
    for ln in lines:
        p = [(float(x) * K - 0.5, float(y) * K - 0.5) for x, y in ln]
        if len(p) == 1 or (len(p) == 2 and p[0] == p[1]):
            d.point(p[0], fill=255)
        else:
            d.line(p, fill=255, width=1)
    return np.asarray(im) > 0


def mismatch(browser: np.ndarray, ours: np.ndarray, reach_px: float) -> dict[str, float]:
    """How far (screenshot px) each picture strays from the other: the 99.5th percentile and
    the maximum, both ways, and the difference of their extents."""
    if not browser.any() or not ours.any():
        return {"ours_to_browser": np.inf, "browser_to_ours": np.inf, "extent": np.inf,
                "ours_max": np.inf, "browser_max": np.inf}  # fmt: skip
    d_b = ndimage.distance_transform_edt(~browser)
    d_o = ndimage.distance_transform_edt(~ours)
    o2b = d_b[ours]
    b2o = np.maximum(d_o[browser] - reach_px, 0.0)
    yb, xb = np.nonzero(browser)
    yo, xo = np.nonzero(ours)
    ext_b = np.array([xb.min(), yb.min(), xb.max(), yb.max()], float)
    ext_o = np.array([xo.min(), yo.min(), xo.max(), yo.max()], float)
    return {
        "ours_to_browser": float(np.percentile(o2b, 99.5)),
        "browser_to_ours": float(np.percentile(b2o, 99.5)),
        "ours_max": float(o2b.max()),
        "browser_max": float(b2o.max()),
        "extent": float(np.maximum(np.abs(ext_b - ext_o) - reach_px, 0.0).max()),
    }
