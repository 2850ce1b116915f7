"""`magnasketch strokes`: any drawing input to ordered strokes (strokes.svg, preview, JSON stats)."""

from __future__ import annotations

import re
from pathlib import Path

import typer

from magnasketch.cli.app import app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config
from magnasketch.errors import UserError

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "": 1.0}
_INPUT_HELP = (
    "SVG, PNG/JPEG, CSV of x,y points, text:Hello, shape:NAME[:k=v,...] "
    "(figure8, circle, spiral, star, lissajous, rect), example:cat, or a strokes.svg."
)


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


@app.command("strokes")
def strokes_cmd(
    source: str = typer.Argument(..., metavar="INPUT", help=_INPUT_HELP),
    output: Path = typer.Option(
        Path("strokes.svg"), "--output", "-o", help="strokes.svg to write."
    ),
    preview: Path | None = typer.Option(None, "--preview", help="Also write a preview PNG."),
    board: str | None = typer.Option(
        None, "--board", help="Board size WxH, e.g. 0.4x0.3 or 400x300mm."
    ),
    margin: str | None = typer.Option(
        None, "--margin", help="Free margin on every side (m, or 10mm)."
    ),
    fit: str | None = typer.Option(
        None, "--fit", help="contain (fill the board), shrink (native size unless too big), none."
    ),
    rotate: float | None = typer.Option(None, "--rotate", help="Rotate counter-clockwise (deg)."),
    start: str | None = typer.Option(None, "--start", help="Start (take-off) point X,Y in m."),
    order: str | None = typer.Option(None, "--order", help="2opt (default), greedy or none."),
    simplify: str | None = typer.Option(None, "--simplify", help="Simplify tolerance (m or mm)."),
    min_length: str | None = typer.Option(None, "--min-length", help="Drop shorter strokes."),
    threshold: float | None = typer.Option(None, "--threshold", help="Image ink threshold 0..255."),
    invert: bool | None = typer.Option(None, "--invert/--no-invert", help="Light ink on dark."),
    skeleton: str | None = typer.Option(None, "--skeleton", help="zhang (paper) or lee."),
    font: str | None = typer.Option(None, "--font", help="Hershey font (futural, scripts, ...)."),
    text_mode: str | None = typer.Option(None, "--text-mode", help="hershey or skeleton (paper)."),
    split_factor: float | None = typer.Option(
        None, "--split-factor", help="Point CSV: gap over this many median spacings lifts the pen."
    ),
    y_up: bool = typer.Option(
        False, "--y-up", help="Point CSV is y-up (default: SVG pixels, y down)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the statistics as JSON."),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Turn INPUT into ordered strokes on the board and write strokes.svg (board mm, order kept)."""
    import json

    from magnasketch.drawing import load_drawing_notes, write_strokes_svg
    from magnasketch.drawing.preview import preview_png_bytes
    from magnasketch.fileio import atomic_write_bytes

    cfg = get_config(preset, config)
    opts: dict[str, object] = {
        "board_size_m": parse_board(board) if board else None,
        "margin_m": parse_length(margin, "--margin") if margin else None,
        "fit": fit,
        "rotate_deg": rotate,
        "start_m": parse_point(start, "--start") if start else None,
        "order": order,
        "simplify_tolerance_m": parse_length(simplify, "--simplify") if simplify else None,
        "min_stroke_length_m": parse_length(min_length, "--min-length") if min_length else None,
        "threshold": threshold,
        "invert": invert,
        "skeleton": skeleton,
        "font": font,
        "text_mode": text_mode,
        "split_factor": split_factor,
        "points_y_down": False if y_up else None,
    }
    drawing, notes = load_drawing_notes(source, cfg, **opts)
    for n in notes:
        typer.secho(f"note: {n}", fg="yellow", err=True)
    start_m = opts["start_m"] or cfg.drawing.start_xy_m
    png = preview_png_bytes(drawing, start_m=start_m) if preview is not None else None  # type: ignore[arg-type]
    for target in (output, preview):
        if target is not None and target.is_dir():
            raise UserError(f"{target} is a folder: give a file name for the output")
    try:
        write_strokes_svg(drawing, output)
        if preview is not None and png is not None:
            atomic_write_bytes(preview, png)
    except OSError as e:
        raise UserError(f"cannot write {e.filename or output}: {e.strerror}") from None
    stats = drawing.summary()
    if as_json:
        typer.echo(json.dumps(stats))
        return
    typer.echo(
        f"{stats['strokes']} strokes, pen down {stats['pen_down_m']:.3f} m, pen up "
        f"{stats['pen_up_m']:.3f} m, {stats['lifts']} lifts -> {output}"
        + (f" (preview {preview})" if preview else "")
    )
