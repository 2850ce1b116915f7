"""The main job: draw (every stage in one command) and demo."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli import drawing_opts as dopt
from magnasketch.cli.app import app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config
from magnasketch.cli.outputs import output_folder

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "cat.svg"


def _draw(spec: str, out: Path, preset: str | None, config: Path | None, uri: str, seed: int,
          horizon: int | None, drawing: dict[str, object] | None = None) -> None:  # fmt: skip
    from magnasketch.pipeline import run_draw
    from magnasketch.progress import stage

    output_folder(out)
    cfg = get_config(preset, config)
    if drawing:
        cfg = dopt.with_drawing_options(cfg, drawing)
    res = run_draw(
        spec, out, cfg, uri=uri, seed=seed, horizon=horizon, say=typer.echo, progress=stage,
        ask=lambda q: typer.confirm(q, default=True),
    )
    m = res.metrics
    if m:
        typer.echo("")
        _row(
            "spatial error (ink to the strokes)",
            m,
            "spatial_error_mean_m",
            "mm",
            1e3,
            extra=("p95", "spatial_error_p95_m"),
        )
        te = m.get("temporal_error_mean_m")
        if isinstance(te, dict):
            typer.echo("  body against its setpoints (mean |error|): " + ", ".join(
                f"{k} {v * 1e3:.1f} mm" for k, v in te.items() if isinstance(v, int | float)))  # fmt: skip
        _row("coverage of the strokes", m, "coverage", "%", 100)
        stray, ink = m.get("stray_ink_m"), m.get("ink_length_m")
        if isinstance(stray, int | float):
            share = f" ({100 * stray / ink:.1f} % of the ink)" if isinstance(ink, int | float) and ink else ""
            typer.echo(f"  stray ink (off the strokes): {stray * 1e3:.1f} mm{share}")
        _shape_rows(m)
        _row("flight time", m, "flight_s", "s", 1)
        for j in m.get("joins") or []:
            if isinstance(j.get("coverage"), int | float):
                typer.echo(f"  join at ({j['xy_m'][0] * 1e3:+.1f}, {j['xy_m'][1] * 1e3:+.1f}) mm: "
                           f"coverage {j['coverage'] * 100:.1f} %, stray ink {j['stray_ink_m'] * 1e3:.1f} mm")  # fmt: skip
    typer.echo(
        f"\nfiles in {out}/: " + ", ".join(p.name for p in res.files.values() if p.is_file())
    )
    typer.echo(f"report: {(out / 'report.html').resolve()}")


def _shape_rows(m: dict) -> None:
    """The ink after the best rigid fit to the strokes, and how far that fit moved it."""
    mean, cov, shift = (m.get(k) for k in ("aligned_spatial_error_mean_m", "aligned_coverage",
                                           "placement_offset_m"))  # fmt: skip
    if not isinstance(mean, int | float) or not isinstance(cov, int | float):
        return
    typer.echo(f"  the drawing's shape (after the best rigid fit): {mean * 1e3:.2f} mm (mean), "
               f"coverage {cov * 100:.1f} %")  # fmt: skip
    if isinstance(shift, dict) and isinstance(m.get("placement_yaw_deg"), int | float):
        typer.echo(
            f"  it sits ({shift['x'] * 1e3:+.1f}, {shift['y'] * 1e3:+.1f}) mm, "
            f"{m['placement_yaw_deg']:+.1f} deg from where it was placed (the positioning moves "
            "between calibrating the board and flying)"
        )


def _row(
    label: str, m: dict, key: str, unit: str, scale: float, extra: tuple[str, str] | None = None
) -> None:
    v = m.get(key)
    if not isinstance(v, int | float):
        return
    txt = f"  {label}: {v * scale:.2f} {unit}"
    if extra and isinstance(m.get(extra[1]), int | float):
        txt += f" (mean), {extra[0]} {m[extra[1]] * scale:.2f} {unit}"
    typer.echo(txt)


@app.command("draw")
@dopt.takes_drawing_options
def draw(
    input: str = typer.Argument(
        ..., help="SVG, PNG/JPEG, x,y CSV, text:Hello or shape:figure8 (see 'strokes --help')."
    ),
    output: Path = typer.Option(
        Path("out"), "--output", "-o", help="Folder for every file of the run."
    ),
    uri: str = typer.Option(
        "sim://",
        "--uri",
        help="sim:// (built-in simulator) or a Crazyflie URI: radio://0/80/2M/E7E7E7E7E7, usb://0, udp://127.0.0.1:19850.",
    ),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
    seed: int = typer.Option(0, help="Simulator noise seed."),
    horizon: int | None = typer.Option(None, "--horizon", "-N", help="MPC horizon (steps)."),
    drawing: dict[str, object] | None = None,
) -> None:
    """Draw INPUT: strokes -> timed reference -> MPC trajectory -> flight -> ink, metrics, report.

    Writes strokes.svg, preview.png, reference.csv, trajectory.csv, log.csv, ink.png, metrics.json and
    report.html into the output folder; unchanged stages are reused on a re-run. The drawing
    options (--board, --fit, --font, ...) are those of 'strokes'. A drawing longer than a
    battery is flown in parts, one battery each, in OUT/parts/ (docs/battery.md)."""
    _draw(input, output, preset, config, uri, seed, horizon, drawing)


@app.command("demo")
def demo(
    output: Path = typer.Option(
        Path("out/demo"), "--output", "-o", help="Folder for the demo run."
    ),
) -> None:
    """Draw the bundled cat on the built-in simulator and print where the report is."""
    _draw(str(EXAMPLE), output, None, None, "sim://", 0, None)


@app.command("compare")
def compare(
    input: str | None = typer.Argument(None, help="A drawing (any draw input); or use --drawings."),
    output: Path = typer.Option(
        Path("out/compare"), "--output", "-o", help="Folder for the results."
    ),
    drawings: str | None = typer.Option(
        None, help="Comma-separated: figure8,circle,cloud,cat or inputs."
    ),
    seeds: int = typer.Option(3, help="Noise seeds per method."),
    methods: str = typer.Option(
        ",".join(("hl", "mpc-free", "mpc-magnet", "ours")), help="Methods to run."
    ),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """The paper's experiment in the simulator: its HL baseline, its MPC without and with magnet
    dynamics through the PID low-level commander, and our pipeline; same drawings and seeds."""
    from magnasketch.errors import UserError
    from magnasketch.paper.comparison import run_compare
    from magnasketch.progress import stage

    output_folder(output)
    names = [d for d in (drawings.split(",") if drawings else []) if d] + ([input] if input else [])
    if not names:
        raise UserError("give a drawing or --drawings figure8,circle,cloud")
    cfg = get_config(preset, config)
    run_compare(names, output, cfg, seeds=seeds, methods=tuple(m for m in methods.split(",") if m),
                say=typer.echo, progress=stage)  # fmt: skip
    typer.echo((output / "comparison.md").read_text())
