"""SVG ``<text>`` drawn in a Hershey single-stroke font at its place, size and anchor.

Coordinates are CSS pixels, y down, in the same frame as the paths vpype reads (every ancestor
transform and the root viewBox applied). A ``<text>`` is drawn as one line: its ``<tspan>``
children are joined into its string (their own x/y/dx/dy are not followed).
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET

import numpy as np

CAP_EM = 0.7  # a font's capitals are about 0.7 of its font-size


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def flatten_text_elements(root: ET.Element) -> int:
    """Replace each ``<text>``'s content by its whole string (tspans joined); the number of
    ``<text>`` elements with visible characters."""
    n = 0
    for el in root.iter():
        if isinstance(el.tag, str) and _local(el.tag) == "text":
            s = " ".join("".join(el.itertext()).split())
            for child in list(el):
                el.remove(child)
            el.text = s
            n += bool(s)
    return n


def svg_text_strokes(
    document: str, font: str, notes: list[str]
) -> tuple[list[np.ndarray], list[str]]:
    """Polylines (px, y down) of every ``<text>`` in ``document`` (flattened by
    :func:`flatten_text_elements`), and the strings drawn. ``font``: a Hershey font name."""
    import svgelements

    from magnasketch.drawing.text import hershey_strokes

    svg = svgelements.SVG.parse(io.StringIO(document), ppi=96.0)
    out: list[np.ndarray] = []
    drawn: list[str] = []
    for e in svg.elements():
        if not isinstance(e, svgelements.Text) or not (e.text or "").strip():
            continue
        if e.values.get("visibility", "") in ("hidden", "collapse"):
            continue
        strokes, cap = hershey_strokes(e.text, font, notes)
        size = float(e.font_size or 16.0)
        k = CAP_EM * size / cap  # px per font unit
        allx = np.concatenate(strokes)[:, 0]
        width = float(allx.max()) if len(allx) else 0.0
        shift = {"middle": width / 2, "end": width}.get(str(e.anchor), 0.0)
        m = e.transform
        for s in strokes:
            x = float(e.x or 0.0) + (s[:, 0] - shift) * k
            y = float(e.y or 0.0) + (s[:, 1] - 9.0) * k  # Hershey's baseline is at y = 9
            out.append(np.column_stack([m.a * x + m.c * y + m.e, m.b * x + m.d * y + m.f]))
        drawn.append(e.text)
    return out, drawn
