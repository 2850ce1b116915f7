"""``magnasketch refine``: learn better setpoints from real flights (iterative learning control)."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli.app import app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config


@app.command("refine")
def refine_cmd(
    folder: Path = typer.Argument(..., help="The output folder of 'magnasketch draw'."),
    uri: str = typer.Option(
        ..., "--uri", help="The drone: radio://0/80/2M/E7E7E7E7E7, udp://HOST:PORT, or sim://."
    ),
    flights: int = typer.Option(
        3, "--flights", "-n", help="Flights to fly (the first flies draw's setpoints)."
    ),
    yes: bool = typer.Option(
        False, "--yes", "-y", help="Do not ask to wipe the board between flights."
    ),
    gain: float = typer.Option(0.6, "--gain", help="Learning gain per flight, in (0, 1]."),
    learn: str = typer.Option(
        "structured",
        "--learn",
        help="structured: learn the error's repeatable part (velocity, acceleration, jerk, "
        "friction terms fitted to the flight); free: all of it, low-passed.",
    ),
    learn_z: bool = typer.Option(
        True, "--learn-z/--no-learn-z", help="Also correct the height setpoints."
    ),
    board: str | None = typer.Option(
        None,
        "--board",
        help="Board pose x,y,z[,yaw_deg] in the positioning frame (default: the config's).",
    ),
    seed: int = typer.Option(0, "--seed", help="sim://: random seed of the first flight."),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Fly FOLDER's drawing N times; after each flight correct the setpoints from its log (the
    stylus tip from the onboard estimate, against the reference), keep the best, and write them
    back to FOLDER/setpoints.csv (the previous ones kept as setpoints.before-refine.csv).
    FOLDER/refine/ gets a folder per flight and summary.csv. -c: the drone's configuration (e.g.
    the drone.toml of 'identify'): the learning model is the simulator with it."""
    import dataclasses

    import click

    from magnasketch.board import BoardPose, parse_board
    from magnasketch.errors import UserError
    from magnasketch.flight.backend import Backend
    from magnasketch.flight.run import make_backend
    from magnasketch.refine import LearningSettings, read_draw_output, refine

    if not 1 <= flights <= 20:
        raise UserError(f"--flights {flights}: give 1 to 20")
    if not 0.0 < gain <= 1.0:
        raise UserError(f"--gain {gain}: give a number in (0, 1]")
    if learn not in ("structured", "free"):
        raise UserError(f"--learn {learn!r}: use structured or free")
    draw = read_draw_output(folder)
    cfg = get_config(preset, config)
    pose = parse_board(board) if board else BoardPose.from_config(cfg.flight)
    fc = dataclasses.replace(cfg.flight, board_origin_m=pose.origin_m, board_yaw_rad=pose.yaw_rad)
    cfg = dataclasses.replace(cfg, flight=fc)
    start = (float(draw.setpoints.pos[0, 0]), float(draw.setpoints.pos[0, 1]))

    def backend_for(k: int) -> Backend:
        return make_backend(uri, cfg, pose, seed=seed + k - 1, start_xy=start)

    def confirm(k: int) -> bool:
        if yes:
            return True
        try:
            return typer.confirm(
                f"flight {k} of {flights}: wipe the board, then confirm", default=True
            )
        except click.exceptions.Abort:
            return False

    typer.echo(f"refining {folder} on {uri}: {flights} flights, controller {cfg.flight.controller}")
    try:
        res = refine(draw, cfg, pose, backend_for, flights=flights, confirm=confirm,
                     settings=LearningSettings(gain=gain, mode=learn, learn_z=learn_z), say=typer.echo)  # fmt: skip
    except KeyboardInterrupt:
        typer.secho("interrupted: the drone was landed; the best setpoints so far are kept",
                    fg="yellow", err=True)  # fmt: skip
        raise typer.Exit(130) from None
    if res.best_flight is None:
        typer.secho("no flight landed normally: nothing was learned", fg="yellow", err=True)
        raise typer.Exit(1)
