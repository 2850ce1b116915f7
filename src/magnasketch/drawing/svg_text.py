"""SVG ``<text>`` drawn in a Hershey single-stroke font at its place, size and anchor.

A ``<text>`` is drawn as one line: its ``<tspan>`` children are joined into its string (their
own x/y/dx/dy are not followed). Coordinates are the text element's user units, y down; the
walker (:mod:`svg_walk`) applies its transforms.
"""

from __future__ import annotations

import numpy as np

CAP_EM = 0.7  # a font's capitals are about 0.7 of its font-size


def text_polylines(
    text: str, x: float, y: float, size: float, anchor: str, font: str, notes: list[str]
) -> list[np.ndarray]:
    """Polylines (user units, y down) of ``text`` with its baseline starting at (x, y) (or
    centred or ending there, by the SVG ``text-anchor``), capitals ``CAP_EM * size`` high.
    ``font``: a Hershey font name; glyphs it lacks are reported in ``notes``."""
    from magnasketch.drawing.text import hershey_strokes

    strokes, cap = hershey_strokes(text, font, notes)
    if not strokes:
        return []
    k = CAP_EM * float(size or 16.0) / cap  # user units per font unit
    allx = np.concatenate(strokes)[:, 0]
    width = float(allx.max()) if len(allx) else 0.0
    shift = {"middle": width / 2, "end": width}.get(anchor, 0.0)
    return [
        np.column_stack([x + (s[:, 0] - shift) * k, y + (s[:, 1] - 9.0) * k])  # baseline y = 9
        for s in strokes
    ]
