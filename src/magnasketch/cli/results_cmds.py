"""Results commands: analyze (the paper's error table for flight logs)."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli.app import app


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

    groups = [parse_group(g) for g in (group or [])]
    result = analyze(logs or [], groups)
    if csv_out is not None:
        atomic_write_text(csv_out, to_csv_text(result))
    if json_out:
        typer.echo(to_json_text(result))
    else:
        typer.echo(format_table(result), nl=False)
        if csv_out is not None:
            typer.echo(f"wrote {csv_out}")
