"""The drawing options (``--board``, ``--fit``, ``--font``, ...) shared by every command that turns
an input into strokes (strokes, plan, draw), and their parsing into the configuration.

Each option overrides one key of ``[board]`` or ``[drawing]`` (named in its help), so a note
or an error that suggests an option works on whichever of these commands printed it.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
from collections.abc import Callable
from typing import Any

import typer

from magnasketch.config import Config
from magnasketch.errors import UserError

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "": 1.0}


def parse_length(text: str, what: str) -> float:
    """'0.02', '20mm', '2cm' or '0.02m' to metres."""
    m = re.fullmatch(r"\s*([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(mm|cm|m)?\s*", text)
    if not m:
        raise UserError(f"{what} {text!r} is not a length: write e.g. 0.02 (m) or 20mm")
    return float(m[1]) * _UNITS[m[2] or ""]


def parse_board(text: str) -> tuple[float, float]:
    """'0.4x0.3' (m) or '400x300mm' to (width, height) in metres."""
    m = re.fullmatch(r"\s*([0-9.eE+-]+)\s*[xX*]\s*([0-9.eE+-]+)\s*(mm|cm|m)?\s*", text)
    if not m:
        raise UserError(f"--board {text!r}: write WIDTHxHEIGHT, e.g. 0.4x0.3 (m) or 400x300mm")
    try:
        w, h = float(m[1]), float(m[2])
    except ValueError:
        raise UserError(f"--board {text!r}: width and height must be numbers") from None
    k = _UNITS[m[3] or ""]
    return w * k, h * k


def parse_point(text: str, what: str) -> tuple[float, float]:
    """'x,y' in metres (board frame) to a tuple."""
    parts = text.replace(" ", "").split(",")
    try:
        x, y = (float(p) for p in parts)
    except ValueError:
        raise UserError(f"{what} {text!r}: write X,Y in metres, e.g. -0.18,-0.13") from None
    return x, y


BoardOpt = typer.Option(
    None, "--board", help="Board size WxH, e.g. 0.4x0.3 or 400x300mm (board.width_m, height_m)."
)
MarginOpt = typer.Option(
    None, "--margin", help="Free margin on every side (m, or 10mm; board.margin_m)."
)
FitOpt = typer.Option(
    None,
    "--fit",
    help="contain (fill the board), shrink (native size unless too big), none (drawing.fit).",
)
RotateOpt = typer.Option(None, "--rotate", help="Rotate counter-clockwise (deg).")
StartOpt = typer.Option(None, "--start", help="Start (take-off) point X,Y in m, board frame.")
OrderOpt = typer.Option(None, "--order", help="Stroke order: 2opt (default), greedy or none.")
SimplifyOpt = typer.Option(None, "--simplify", help="Simplify tolerance (m or mm).")
MinLengthOpt = typer.Option(None, "--min-length", help="Drop shorter strokes (m or mm).")
ThresholdOpt = typer.Option(None, "--threshold", help="Image ink threshold 0..255.")
InvertOpt = typer.Option(None, "--invert/--no-invert", help="Image: light ink on dark.")
SkeletonOpt = typer.Option(None, "--skeleton", help="Image skeleton method: zhang (paper) or lee.")
FontOpt = typer.Option(
    None,
    "--font",
    help="Text font: a Hershey font (futural, scripts, ...) or, with --text-mode skeleton, a .ttf.",
)
TextModeOpt = typer.Option(None, "--text-mode", help="Text: hershey or skeleton (the paper's).")
HatchOpt = typer.Option(
    None,
    "--hatch",
    help="Fill policy: by default a stroked SVG shape draws its stroke's centreline once and a "
    "fill-only shape (or a filled region of an image) its outline; --hatch 3mm also fills them "
    "with lines this far apart (drawing.hatch_spacing_m; 0 = off).",
)
HatchAngleOpt = typer.Option(
    None, "--hatch-angle", help="Hatch line angle, deg counter-clockwise (drawing.hatch_angle_deg)."
)
OccludeOpt = typer.Option(
    None,
    "--occlude/--no-occlude",
    help="SVG hidden-line removal: what a later filled shape covers is not drawn (drawing.occlude).",
)
DetailOpt = typer.Option(
    None,
    "--simplify-detail/--keep-detail",
    help="SVG: cut out overlapping duplicates and detail under the ink width (default on; "
    "drawing.simplify_detail).",
)
FillRegionsOpt = typer.Option(
    None,
    "--fill-regions/--no-fill-regions",
    help="Image: draw filled regions by their outline, not a skeleton (default on; "
    "drawing.image_regions).",
)
FillWidthOpt = typer.Option(
    None,
    "--fill-width",
    help="Image: a blob wider than this on the board can be a filled region (m or mm; "
    "drawing.image_fill_width_m).",
)
BorderLinesOpt = typer.Option(
    None,
    "--drop-border-lines/--keep-border-lines",
    help="Image: drop a page frame or ruler lines touching the border (default on; "
    "drawing.image_drop_border_lines).",
)


def drawing_overrides(
    board: str | None = None,
    margin: str | None = None,
    fit: str | None = None,
    rotate: float | None = None,
    start: str | None = None,
    order: str | None = None,
    simplify: str | None = None,
    min_length: str | None = None,
    threshold: float | None = None,
    invert: bool | None = None,
    skeleton: str | None = None,
    font: str | None = None,
    text_mode: str | None = None,
    hatch: str | None = None,
    hatch_angle: float | None = None,
    occlude: bool | None = None,
    detail: bool | None = None,
    fill_regions: bool | None = None,
    fill_width: str | None = None,
    border_lines: bool | None = None,
) -> dict[str, object]:
    """The command-line drawing options as ``{config section: {key: value}}``, parsed (lengths
    in metres); options not given are left out."""
    size = parse_board(board) if board else None
    board_keys = {
        "width_m": size[0] if size else None,
        "height_m": size[1] if size else None,
        "margin_m": parse_length(margin, "--margin") if margin else None,
    }
    drawing_keys = {
        "fit": fit,
        "rotate_deg": rotate,
        "start_xy_m": parse_point(start, "--start") if start else None,
        "order": order,
        "simplify_tolerance_m": parse_length(simplify, "--simplify") if simplify else None,
        "min_stroke_length_m": parse_length(min_length, "--min-length") if min_length else None,
        "image_threshold": threshold,
        "image_invert": invert,
        "image_skeleton": skeleton,
        "text_font": font,
        "text_mode": text_mode,
        "hatch_spacing_m": parse_length(hatch, "--hatch") if hatch else None,
        "hatch_angle_deg": hatch_angle,
        "occlude": occlude,
        "simplify_detail": detail,
        "image_regions": fill_regions,
        "image_fill_width_m": parse_length(fill_width, "--fill-width") if fill_width else None,
        "image_drop_border_lines": border_lines,
    }
    return {
        "board": {k: v for k, v in board_keys.items() if v is not None},
        "drawing": {k: v for k, v in drawing_keys.items() if v is not None},
    }


_OPTIONS: dict[str, tuple[object, Any]] = {
    "board": (str | None, BoardOpt),
    "margin": (str | None, MarginOpt),
    "fit": (str | None, FitOpt),
    "rotate": (float | None, RotateOpt),
    "start": (str | None, StartOpt),
    "order": (str | None, OrderOpt),
    "simplify": (str | None, SimplifyOpt),
    "min_length": (str | None, MinLengthOpt),
    "threshold": (float | None, ThresholdOpt),
    "invert": (bool | None, InvertOpt),
    "skeleton": (str | None, SkeletonOpt),
    "font": (str | None, FontOpt),
    "text_mode": (str | None, TextModeOpt),
    "hatch": (str | None, HatchOpt),
    "hatch_angle": (float | None, HatchAngleOpt),
    "occlude": (bool | None, OccludeOpt),
    "detail": (bool | None, DetailOpt),
    "fill_regions": (bool | None, FillRegionsOpt),
    "fill_width": (str | None, FillWidthOpt),
    "border_lines": (bool | None, BorderLinesOpt),
}
"""The drawing options by parameter name: (type, Typer option)."""


def takes_drawing_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """Give a CLI command the drawing options: Typer sees them after the command's own
    parameters, and the command receives them parsed as its ``drawing`` parameter
    (:func:`drawing_overrides`)."""
    sig = inspect.signature(command)
    own = [p for name, p in sig.parameters.items() if name != "drawing"]
    added = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=option,
                               annotation=kind) for name, (kind, option) in _OPTIONS.items()]  # fmt: skip

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        given = {name: kwargs.pop(name, None) for name in _OPTIONS}
        return command(*args, drawing=drawing_overrides(**given), **kwargs)

    run.__signature__ = sig.replace(parameters=[*own, *added])  # type: ignore[attr-defined]
    return run


def with_drawing_options(cfg: Config, overrides: dict[str, object]) -> Config:
    """``cfg`` with the ``[board]`` and ``[drawing]`` keys of :func:`drawing_overrides` replaced,
    checked the way the drawing stage checks them (UserError naming the bad value)."""
    from magnasketch.drawing import DrawOptions

    board = dataclasses.replace(cfg.board, **overrides.get("board", {}))  # type: ignore[arg-type]
    drawing = dataclasses.replace(cfg.drawing, **overrides.get("drawing", {}))  # type: ignore[arg-type]
    out = dataclasses.replace(cfg, board=board, drawing=drawing)
    DrawOptions.from_config(out)  # refuses impossible values before any work
    return out
