"""strokes.svg: the ordered strokes in board millimetres, one ``<polyline>`` per stroke, in order.

Page = the board, ``width``/``height`` in mm, ``viewBox`` in mm, origin at the board's TOP-LEFT
corner with y down (SVG convention). Board frame (centre origin, y up, m) converts as
``x_mm = 1000 (x + W/2)``, ``y_mm = 1000 (H/2 - y)``. Coordinates are written to 1e-4 mm. The
strokes sit in one Inkscape layer, so the file opens in Inkscape and vpype with the order kept.
The root carries ``data-magnasketch="strokes"`` so it is recognised when read back.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from magnasketch.drawing.model import Drawing
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text

MARKER = "strokes"
_NS = "http://www.w3.org/2000/svg"


def _fmt(v: float) -> str:
    s = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if s == "-0" else s


def strokes_svg_text(drawing: Drawing) -> str:
    """The strokes.svg document as a string."""
    W, H = drawing.board_size_m
    wmm, hmm = W * 1000.0, H * 1000.0
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="{_NS}" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
        f'width="{_fmt(wmm)}mm" height="{_fmt(hmm)}mm" viewBox="0 0 {_fmt(wmm)} {_fmt(hmm)}" '
        f'data-magnasketch="{MARKER}" data-board-m="{W!r} {H!r}">',
        f"<title>magnasketch strokes: {len(drawing.strokes)} strokes, drawn in document order"
        "</title>",
        '<g id="strokes" inkscape:groupmode="layer" inkscape:label="1 strokes" fill="none" '
        'stroke="#1f2a44" stroke-width="0.6" stroke-linecap="round" stroke-linejoin="round">',
    ]
    for i, s in enumerate(drawing.strokes):
        x = (s[:, 0] + W / 2) * 1000.0
        y = (H / 2 - s[:, 1]) * 1000.0
        pts = " ".join(f"{_fmt(a)},{_fmt(b)}" for a, b in zip(x.tolist(), y.tolist(), strict=True))
        lines.append(f'<polyline id="s{i}" points="{pts}"/>')
    lines += ["</g>", "</svg>", ""]
    return "\n".join(lines)


def write_strokes_svg(drawing: Drawing, path: str | os.PathLike[str]) -> None:
    """Write ``drawing`` to ``path`` as strokes.svg (atomically)."""
    atomic_write_text(path, strokes_svg_text(drawing))


def is_strokes_svg(data: bytes) -> bool:
    """True when the bytes look like a strokes.svg we wrote (marker on the root element)."""
    head = data[:2000]
    return f'data-magnasketch="{MARKER}"'.encode() in head


def read_strokes_svg(path: str | os.PathLike[str]) -> Drawing:
    """Read a strokes.svg written by :func:`write_strokes_svg`: same strokes, same order."""
    from magnasketch.drawing.svg import safe_parse_xml

    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise UserError(f"cannot read {p}: {e.strerror}") from None
    root = safe_parse_xml(p, data)
    if root.get("data-magnasketch") != MARKER:
        raise UserError(f"{p} is not a magnasketch strokes.svg: run 'magnasketch strokes' on it")
    try:
        W, H = (float(v) for v in root.get("data-board-m", "").split())
    except ValueError:
        raise UserError(f"{p}: missing or bad data-board-m board size on the <svg> root") from None
    if not (np.isfinite([W, H]).all() and W > 0 and H > 0):
        raise UserError(f"{p}: board size must be positive")
    strokes = []
    for el in root.iter(f"{{{_NS}}}polyline"):
        raw = el.get("points", "").replace(",", " ").split()
        try:
            v = np.array([float(t) for t in raw], dtype=np.float64)
        except ValueError:
            raise UserError(f"{p}: stroke {el.get('id', '?')} has non-numeric points") from None
        if len(v) < 2 or len(v) % 2:
            raise UserError(f"{p}: stroke {el.get('id', '?')} has an odd or empty point list")
        xy = v.reshape(-1, 2) / 1000.0
        strokes.append(np.column_stack([xy[:, 0] - W / 2, H / 2 - xy[:, 1]]))
    if any(not np.isfinite(s).all() for s in strokes):
        raise UserError(f"{p}: strokes hold non-finite coordinates")
    if not strokes:
        raise UserError(f"{p} holds no strokes")
    return Drawing(strokes=tuple(strokes), board_size_m=(W, H))
