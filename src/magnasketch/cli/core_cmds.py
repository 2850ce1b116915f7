"""Foundation commands: config show, model check, optimize, bench mpc."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli.app import app, bench_app, config_app, model_app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config
from magnasketch.cli.outputs import output_file


@config_app.command("show")
def config_show(
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Print every parameter with its value, unit and meaning, as TOML you can copy into a --config
    file and edit."""
    from magnasketch.config import iter_fields

    cfg = get_config(preset, config)
    typer.echo(f'# magnasketch configuration\npreset = "{cfg.preset}"')
    section = None
    for sec, name, value, unit, doc in iter_fields(cfg):
        if sec != section:
            typer.echo(f"\n[{sec}]")
            section = sec
        unit_txt = f"[{unit}] " if unit else ""
        typer.echo(f"{name} = {_toml(value)}  # {unit_txt}{doc}")


def _toml(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, tuple):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)  # floats round-trip exactly


@model_app.command("check")
def model_check(
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Equilibrium residuals (must be ~0), hover commands and the infinite-horizon LQR's largest
    closed-loop eigenvalue magnitude (must be < 1), free hover and in contact."""
    import numpy as np

    from magnasketch.model.equilibrium import hover, in_contact
    from magnasketch.model.linearize import dlqr, equilibrium_residual, linearize
    from magnasketch.model.params import MASS, pack, without_friction
    from magnasketch.mpc.tracker import cost_matrices

    cfg = get_config(preset, config)
    m, h = cfg.model, cfg.mpc.dt_s
    p = pack(m)
    Q, R = cost_matrices(cfg)
    points = [("free hover (z = 1 m)", *hover(m, z=1.0))]
    if m.contact == "compliant":
        pre = cfg.mpc.linearize_preload_m
        points.append((f"in contact (preload {pre * 1e3:g} mm)", *in_contact(m, pre)))
    ok = True
    typer.echo(f"preset {cfg.preset}: mass {p[MASS] * 1e3:.3f} g, contact model {m.contact}")
    for name, x, u in points:
        res = equilibrium_residual(p, x, u, h)
        lin = linearize(without_friction(p), x, u, h)
        K, _ = dlqr(lin.A, lin.B, Q, R)
        eig = float(np.max(np.abs(np.linalg.eigvals(lin.A - lin.B @ K))))
        inside = m.u_min <= u[0] <= m.u_max
        ok &= res < 1e-6 and eig < 1 and inside
        typer.echo(f"{name}:")
        typer.echo(f"  equilibrium residual |f(x, u) - x| = {res:.2e}")
        typer.echo(
            f"  hover command u = {u[0]:.4f} per motor (bounds [{m.u_min:g}, {m.u_max:g}])"
            + ("" if inside else "  OUTSIDE the bounds")
        )
        typer.echo(
            f"  LQR closed-loop max |eigenvalue| = {eig:.6f} ({'stable' if eig < 1 else 'UNSTABLE'})"
        )
    if not ok:
        raise typer.Exit(1)


@app.command("optimize")
def optimize(
    reference: Path = typer.Argument(
        ..., help="Reference CSV (ours or the paper's 12-column waypoints)."
    ),
    output: Path = typer.Option(..., "--output", "-o", help="Trajectory CSV to write."),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
    horizon: int | None = typer.Option(
        None, "--horizon", "-N", help="MPC horizon in steps (default from the preset)."
    ),
) -> None:
    """Optimise a dynamically feasible full-state trajectory that tracks REFERENCE (receding-horizon
    convex MPC, solved exactly), and print its summary."""
    from magnasketch.mpc.tracker import track
    from magnasketch.progress import stage
    from magnasketch.reference import read_reference
    from magnasketch.trajectory import write_trajectory

    output_file(output, example="trajectory.csv")
    cfg = get_config(preset, config)
    ref = read_reference(reference, dt=cfg.mpc.dt_s)
    with stage("optimising", total=len(ref)) as advance:
        traj, summary = track(ref, cfg, horizon=horizon, progress=advance)
    write_trajectory(traj, output)
    for line in summary.lines():
        typer.echo(line)
    typer.echo(f"wrote {output}")


@bench_app.command("mpc")
def bench_mpc(
    reference: Path | None = typer.Argument(
        None, help="Reference CSV (default: the paper's 1000-step figure-8 from ../shared)."
    ),
    horizons: str = typer.Option("20,75", help="Comma-separated horizons to run."),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
    paper_steps: int = typer.Option(
        8, help="Steps the paper's rebuilt-every-step approach solves."
    ),
) -> None:
    """The paper's approach, cvxpy with parameters, OSQP and ours on the same QPs, side by side."""
    from magnasketch.errors import UserError
    from magnasketch.mpc.bench import format_results, run_benchmark
    from magnasketch.reference import read_reference

    cfg = get_config(preset, config)
    if reference is None:
        reference = (
            Path(__file__).resolve().parents[3].parent
            / "shared/data/paper/waypoints/f8_FD_newstart.csv"
        )
        if not reference.is_file():
            raise UserError(
                "no default reference here: pass a reference CSV (e.g. from 'magnasketch plan')"
            )
    ref = read_reference(reference, dt=cfg.mpc.dt_s)
    try:
        hs = [int(h) for h in horizons.split(",")]
    except ValueError:
        raise UserError(f"--horizons must be comma-separated integers, got {horizons!r}") from None
    for h in hs:
        res = run_benchmark(ref, cfg, h, paper_steps=paper_steps)
        typer.echo(format_results(res, h, len(ref)))
        typer.echo("")
