"""`magnasketch simulate`: fly a trajectory (or the HL baseline) on the virtual Crazyflie."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli.app import app, bench_app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config
from magnasketch.cli.outputs import output_folder
from magnasketch.errors import UserError


@app.command("simulate")
def simulate_cmd(
    trajectory: Path | None = typer.Argument(
        None,
        help="Trajectory CSV (ours or the paper's MPC output) flown with full-state setpoints.",
    ),
    output: Path = typer.Option(
        Path("run"), "--output", "-o", help="Folder for log.csv, ink.png, metrics.json."
    ),
    controller: str | None = typer.Option(
        None, "--controller", help="Onboard controller: pid or mellinger (default paper.controller, the paper's pid)."
    ),
    noise: str | None = typer.Option(
        None, "--noise", help="Position noise: lighthouse or none (default sim.noise)."
    ),
    seed: int | None = typer.Option(None, "--seed", help="Random seed (default sim.seed)."),
    hl_baseline: Path | None = typer.Option(
        None,
        "--hl-baseline",
        help="Fly the paper's HL baseline over this reference CSV instead (one go_to per waypoint).",
    ),
    strokes: Path | None = typer.Option(
        None,
        "--strokes",
        help="strokes.svg with the intended strokes (default: the pen-down part of the path).",
    ),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Fly the paper's way (its flight profile) on the virtual Crazyflie; write the log, the ink
    image and the metrics."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from magnasketch.firmware.interface import CONTROLLERS
    from magnasketch.paper.fly import fly_paper
    from magnasketch.sim.sensors import NOISE_MODELS

    output_folder(output)
    cfg = get_config(preset, config)
    ctrl = controller or cfg.paper.controller
    if ctrl not in CONTROLLERS:
        raise UserError(f"unknown controller {ctrl!r}: choose pid or mellinger")
    nz = noise or cfg.sim.noise
    if nz not in NOISE_MODELS:
        raise UserError(f"unknown noise model {nz!r}: choose lighthouse or none")
    sd = cfg.sim.seed if seed is None else seed
    if (trajectory is None) == (hl_baseline is None):
        raise UserError("give either a TRAJECTORY.csv or --hl-baseline REFERENCE.csv (not both)")
    intended = None
    if strokes is not None:
        from magnasketch.drawing import strokes_svg

        intended = [s for s in strokes_svg.read_strokes_svg(strokes).strokes]
    with Progress(
        TextColumn("simulating"), BarColumn(), TextColumn("{task.fields[t]:.1f} s"),
        TimeRemainingColumn(), transient=True,
    ) as bar:  # fmt: skip
        task = bar.add_task("sim", total=1.0, t=0.0)

        def progress(t: float, total: float) -> None:
            if int(t * 100) % 20 == 0:
                bar.update(task, completed=min(t / max(total, 1e-9), 1.0), t=t)

        kw = dict(controller=ctrl, noise=nz, seed=sd, strokes=intended, progress=progress)
        if hl_baseline is not None:
            from magnasketch.reference import read_reference

            result = fly_paper(cfg, read_reference(hl_baseline), output, **kw)  # type: ignore[arg-type]
        else:
            from magnasketch.trajectory import read_trajectory

            assert trajectory is not None
            result = fly_paper(cfg, read_trajectory(trajectory), output, **kw)  # type: ignore[arg-type]
    m = result.metrics
    te = m["temporal_error_mean_m"]
    assert isinstance(te, dict)
    parts = [f"{k} {1000 * v:.1f}" if v is not None else f"{k} -" for k, v in te.items()]
    typer.echo(f"status: {result.status}")
    typer.echo(f"temporal error mean (mm): {', '.join(parts)}")
    se = m.get("spatial_error_mean_m")
    if se is not None:
        typer.echo(
            f"spatial error mean {1000 * float(se):.1f} mm, p95 {1000 * float(m['spatial_error_p95_m']):.1f} mm, "  # type: ignore[arg-type]
            f"coverage {100 * float(m['coverage']):.0f}%, stray ink {1000 * float(m['stray_ink_m']):.0f} mm"  # type: ignore[arg-type]
        )
    typer.echo(f"wrote {result.log_path}, {result.ink_path}, {result.metrics_path}")
    if result.status != "ok":
        raise typer.Exit(1)


@bench_app.command("sim")
def bench_sim_cmd(
    minutes: float = typer.Option(
        10.0, "--minutes", help="Simulated minutes for the memory check (0 = skip)."
    ),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Simulator real-time factor (15 s flight, 1 kHz physics) and memory over a long flight."""
    from magnasketch.simspeed import report

    report(get_config(preset, config), typer.echo, minutes)
