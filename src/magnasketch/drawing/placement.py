"""Place strokes on the board: y-down to y-up, rotation, scaling and centring.

Board frame: origin at the board CENTRE, x right, y up, metres. (Only strokes.svg uses the
top-left corner as origin, in millimetres with y down, as SVG viewers expect.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from magnasketch.drawing.geometry import bbox
from magnasketch.errors import UserError

FIT_MODES = ("contain", "shrink", "none")


def fit_to_board(
    strokes: Sequence[np.ndarray],
    board_size_m: tuple[float, float],
    margin_m: float,
    *,
    y_down: bool,
    metres_per_unit: float,
    fit: str = "contain",
    rotate_deg: float = 0.0,
    notes: list[str] | None = None,
    what: str = "input",
) -> list[np.ndarray]:
    """Return the strokes in the board frame (m), centred on the board.

    ``metres_per_unit`` is the native size of one input unit; ``fit``: 'contain' scales to fill
    the drawable area (board minus margin on every side, aspect kept), 'shrink' keeps the native
    size unless it does not fit (then scales down and adds a note), 'none' keeps the native size
    and refuses if it leaves the drawable area.
    """
    if fit not in FIT_MODES:
        raise UserError(f"unknown fit mode {fit!r}: use one of {', '.join(FIT_MODES)}")
    W, H = board_size_m
    aw, ah = W - 2 * margin_m, H - 2 * margin_m
    if aw <= 0 or ah <= 0:
        raise UserError(
            f"margin {margin_m:g} m leaves no drawable area on a {W:g} x {H:g} m board: use a smaller --margin"
        )
    pts = [np.array(s, dtype=np.float64) * metres_per_unit for s in strokes]
    if y_down:
        for p in pts:
            p[:, 1] *= -1.0
    if rotate_deg:
        c, s = math.cos(math.radians(rotate_deg)), math.sin(math.radians(rotate_deg))
        R = np.array([[c, s], [-s, c]])  # row vectors: p @ R rotates counter-clockwise
        pts = [p @ R for p in pts]
    x0, y0, x1, y1 = bbox(pts)
    w, h = x1 - x0, y1 - y0
    if w == 0 and h == 0:
        raise UserError(f"{what} is a single point: nothing to draw")
    fill = min(aw / w if w > 0 else math.inf, ah / h if h > 0 else math.inf)
    if fit == "contain":
        scale = fill
    elif fit == "shrink":
        scale = min(1.0, fill)
        if scale < 1.0 and notes is not None:
            notes.append(
                f"{what} is {w:.3g} x {h:.3g} m, scaled by {scale:.3g} to fit the "
                f"{aw:.3g} x {ah:.3g} m drawable area (use a larger --board or smaller size to keep it)"
            )
    else:
        scale = 1.0
        if fill < 1.0 - 1e-9:
            raise UserError(
                f"{what} is {w:.3g} x {h:.3g} m, larger than the {aw:.3g} x {ah:.3g} m drawable "
                "area: use --fit contain, a larger --board or a smaller --margin"
            )
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return [(p - (cx, cy)) * scale for p in pts]
