"""Board and drawing-input settings (owned by the drawing stage)."""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class BoardConfig:
    """The drawable area. Board frame: origin at the board centre, x right, y up, metres."""

    width_m: float = fld(0.40, "m", "drawable width of the board")
    height_m: float = fld(0.30, "m", "drawable height of the board")
    margin_m: float = fld(0.02, "m", "margin kept free on every side")


@dataclass(frozen=True)
class DrawingConfig:
    """Turning inputs into ordered strokes."""

    simplify_tolerance_m: float = fld(0.0, "m", "polyline simplification tolerance (0 = off)")
    min_stroke_length_m: float = fld(0.0, "m", "drop strokes shorter than this (0 = keep all)")
    merge_tolerance_m: float = fld(0.0005, "m", "join strokes whose ends are this close")
