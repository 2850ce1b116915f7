"""Results commands: analyze (the paper's error table), replay (3D HTML) and report."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli.app import app
from magnasketch.cli.outputs import output_file, output_folder


@app.command("analyze")
def analyze_cmd(
    logs: list[Path] = typer.Argument(
        None, help="Flight logs: ours (t,mode,sp_*,est_*,...) or the paper's (x_estimate,...)."
    ),
    group: list[str] = typer.Option(
        None, "--group", "-g", help="NAME=a.csv,b.csv: a group whose mean +- SD is reported."
    ),
    csv_out: Path | None = typer.Option(None, "--csv", help="Also write the table as CSV here."),
    json_out: bool = typer.Option(
        False, "--json", help="Print JSON (metres) instead of the table."
    ),
    report: Path | None = typer.Option(
        None, "--report", help="Also write DIR/report.html with each flight's path and errors."
    ),
) -> None:
    """Mean absolute x/y/z error per log (cm) and per group (mean +- SD), plus spatial error (mm)."""
    from magnasketch.fileio import atomic_write_text
    from magnasketch.results.analyze import (
        analyze,
        format_table,
        parse_group,
        to_csv_text,
        to_json_text,
    )

    output_file(csv_out, "--csv", "errors.csv")
    output_folder(report, "--report")
    groups = [parse_group(g) for g in (group or [])]
    result = analyze(logs or [], groups)
    if csv_out is not None:
        atomic_write_text(csv_out, to_csv_text(result))
    page = None
    if report is not None:
        from magnasketch.results.analysis_report import write_analysis_report

        page = write_analysis_report(report, result)
    if json_out:
        typer.echo(to_json_text(result))
    else:
        typer.echo(format_table(result), nl=False)
        for written in (csv_out, page):
            if written is not None:
                typer.echo(f"wrote {written}")


def _strokes(path: Path | None):  # -> Drawing | None
    if path is None:
        return None
    from magnasketch.drawing.strokes_svg import read_strokes_svg

    return read_strokes_svg(path)


@app.command("replay")
def replay_cmd(
    log: Path = typer.Argument(..., help="Flight log CSV (ours) to replay."),
    output: Path = typer.Option(Path("replay.html"), "--output", "-o", help="HTML file to write."),
    strokes: Path | None = typer.Option(None, "--strokes", help="strokes.svg to show faintly."),
    source: str = typer.Option("true", "--source", help="Positions: true (sim), est or sp."),
) -> None:
    """Write an offline 3D replay (drone, stylus, board, ink appearing) of a flight log."""
    import dataclasses

    from magnasketch.errors import UserError
    from magnasketch.flightlog import read_flight_log
    from magnasketch.results.replay import replay_from_log, write_replay
    from magnasketch.results.settings import DEFAULT_RESULTS

    output_file(output, example="replay.html")
    if source not in ("true", "est", "sp"):
        raise UserError(f"--source must be true, est or sp, not {source!r}")
    cfg = dataclasses.replace(DEFAULT_RESULTS, replay_source=source)
    drawing = _strokes(strokes)
    kw = {"strokes": drawing.strokes, "board_size_m": drawing.board_size_m} if drawing else {}
    try:
        page = replay_from_log(read_flight_log(log), cfg=cfg, title=log.name, **kw)
    except ValueError as e:
        raise UserError(f"{log}: {e}") from None
    typer.echo(f"wrote {write_replay(output, page)}")


@app.command("report")
def report_cmd(
    output: Path = typer.Option(Path("report"), "--output", "-o", help="Folder for report.html."),
    log: Path | None = typer.Option(None, "--log", help="Flight log CSV (ours)."),
    trajectory: Path | None = typer.Option(None, "--trajectory", help="Trajectory CSV."),
    reference: Path | None = typer.Option(None, "--reference", help="Reference CSV."),
    strokes: Path | None = typer.Option(None, "--strokes", help="strokes.svg (the drawing)."),
    metrics: Path | None = typer.Option(None, "--metrics", help="metrics.json to tabulate."),
    ink: Path | None = typer.Option(None, "--ink", help="ink.png from the flight."),
    title: str = typer.Option("Magnasketch report", "--title", help="Page title."),
) -> None:
    """Write a self-contained report.html from whichever stage files are given."""
    import json

    from magnasketch.errors import UserError
    from magnasketch.flightlog import read_flight_log
    from magnasketch.reference import read_reference
    from magnasketch.results.report import write_report
    from magnasketch.trajectory import read_trajectory

    output_folder(output)
    m = None
    if metrics is not None:
        try:
            m = json.loads(metrics.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as e:
            raise UserError(f"metrics {metrics} cannot be read as JSON: {e}") from None
    path = write_report(
        output,
        drawing=_strokes(strokes),
        reference=read_reference(reference) if reference else None,
        trajectory=read_trajectory(trajectory) if trajectory else None,
        log=read_flight_log(log) if log else None,
        metrics=m,
        ink_png=ink,
        title=title,
    )
    typer.echo(f"wrote {path}")
