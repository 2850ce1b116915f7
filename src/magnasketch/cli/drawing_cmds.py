"""`magnasketch strokes`: any drawing input to ordered strokes (strokes.svg, preview, JSON stats)."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli import drawing_opts as dopt
from magnasketch.cli.app import app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config
from magnasketch.cli.outputs import output_file

_INPUT_HELP = (
    "SVG, PNG/JPEG, CSV of x,y points, text:Hello, shape:NAME[:k=v,...] "
    "(figure8, circle, spiral, star, lissajous, rect), example:cat, or a strokes.svg."
)


@app.command("strokes")
@dopt.takes_drawing_options
def strokes_cmd(
    source: str = typer.Argument(..., metavar="INPUT", help=_INPUT_HELP),
    output: Path = typer.Option(
        Path("strokes.svg"), "--output", "-o", help="strokes.svg to write."
    ),
    preview: Path | None = typer.Option(None, "--preview", help="Also write a preview PNG."),
    split_factor: float | None = typer.Option(
        None, "--split-factor", help="Point CSV: gap over this many median spacings lifts the pen."
    ),
    y_up: bool = typer.Option(
        False, "--y-up", help="Point CSV is y-up (default: SVG pixels, y down)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the statistics as JSON."),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
    drawing: dict[str, object] | None = None,
) -> None:
    """Turn INPUT into ordered strokes on the board and write strokes.svg (board mm, order kept).

    Fill policy: a stroked SVG shape draws its stroke's centreline once, a fill-only shape its
    outline (--hatch adds lines inside, --occlude hides what later fills cover); lines are cut
    at clip paths and viewports as a browser shows them. Images: line art by its skeleton,
    filled regions by their outline. What is simplified or not drawn is printed as a note.
    """
    import json

    from magnasketch.drawing import load_drawing_notes, write_strokes_svg
    from magnasketch.drawing.preview import preview_png_bytes
    from magnasketch.fileio import atomic_write_bytes

    output_file(output, example="strokes.svg")
    output_file(preview, "--preview", "preview.png")
    overrides = drawing or dopt.drawing_overrides()
    if split_factor is not None:
        overrides["drawing"]["points_split_factor"] = split_factor  # type: ignore[index]
    if y_up:
        overrides["drawing"]["points_y_down"] = False  # type: ignore[index]
    cfg = dopt.with_drawing_options(get_config(preset, config), overrides)
    drawing, notes = load_drawing_notes(source, cfg)
    for n in notes:
        typer.secho(f"note: {n}", fg="yellow", err=True)
    png = (
        preview_png_bytes(drawing, start_m=cfg.drawing.start_xy_m) if preview is not None else None
    )
    write_strokes_svg(drawing, output)
    if preview is not None and png is not None:
        atomic_write_bytes(preview, png)
    stats = drawing.summary()
    if as_json:
        typer.echo(json.dumps(stats))
        return
    typer.echo(
        f"{stats['strokes']} strokes, pen down {stats['pen_down_m']:.3f} m, pen up "
        f"{stats['pen_up_m']:.3f} m, {stats['lifts']} lifts -> {output}"
        + (f" (preview {preview})" if preview else "")
    )
