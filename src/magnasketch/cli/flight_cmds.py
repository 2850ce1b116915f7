"""Flight commands: fly, sim-server, calibrate-board."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli.app import app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config
from magnasketch.cli.outputs import output_file, output_folder

BoardOpt = typer.Option(
    None,
    "--board",
    help="Board pose in the positioning frame: x,y,z[,yaw_deg] of its centre and drawing surface "
    "(default: flight.board_origin_m / board_yaw_rad from the config).",
)


def _xy(text: str | None, what: str) -> tuple[float, float] | None:
    from magnasketch.errors import UserError

    if text is None:
        return None
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise UserError(f"{what} {text!r}: give two numbers x,y in metres") from None
    return x, y


def _flight_config(preset, config, controller, board, landing):  # noqa: ANN001, ANN202
    import dataclasses

    from magnasketch.board import BoardPose, parse_board

    cfg = get_config(preset, config)
    fc = cfg.flight
    if controller is not None:
        fc = dataclasses.replace(fc, controller=controller)
    if landing is not None:
        fc = dataclasses.replace(fc, land_at_takeoff=False, landing_xy_m=landing)
    pose = parse_board(board) if board else BoardPose.from_config(fc)
    fc = dataclasses.replace(fc, board_origin_m=pose.origin_m, board_yaw_rad=pose.yaw_rad)
    return dataclasses.replace(cfg, flight=fc), pose


@app.command("fly")
def fly_cmd(
    trajectory: Path = typer.Argument(..., help="Trajectory CSV (board frame) from 'optimize'."),
    uri: str = typer.Option(
        "sim://", "--uri", help="sim:// (in-process virtual drone), udp://HOST:PORT, radio://..."
    ),
    out: Path = typer.Option(Path("run"), "--out", "-o", help="Run folder for log.csv etc."),
    controller: str | None = typer.Option(None, "--controller", help="pid or mellinger."),
    board: str | None = BoardOpt,
    landing: str | None = typer.Option(None, "--landing", help="Land at x,y (board frame)."),
    dry_run: bool = typer.Option(
        False, "--dry-run", help="Run every check and print the plan without arming."
    ),
    start: str | None = typer.Option(
        None, "--start", help="sim://: start at x,y (board frame; default: the first setpoint)."
    ),
    seed: int = typer.Option(0, "--seed", help="sim://: random seed."),
    strokes: Path | None = typer.Option(
        None,
        "--strokes",
        help="The drawing's strokes.svg to score the ink against (default: strokes.svg beside "
        "TRAJECTORY, as 'draw' leaves it; without one, the trajectory's pen-down path).",
    ),
    yes: bool = typer.Option(
        False, "--yes", "-y", help="A drawing in parts: do not ask before each battery."
    ),
    from_part: int = typer.Option(
        1, "--from-part", help="A drawing in parts: start at this part (after a stop)."
    ),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Fly a trajectory on a Crazyflie (or a virtual one) safely; writes OUT/log.csv.

    Given a draw folder of a drawing longer than a battery (OUT/ with parts/manifest.json), it
    flies the parts in turn, landing at the parking spot for a fresh battery between them."""
    from magnasketch.cli.flight_parts import fly_parts_cmd, is_parts
    from magnasketch.errors import UserError
    from magnasketch.flight.run import fly, intended_strokes, live_checks, make_backend, plan_flight
    from magnasketch.trajectory import read_trajectory

    if controller is not None and controller not in ("pid", "mellinger"):
        raise UserError(f"--controller {controller!r}: use pid or mellinger")
    if not dry_run:
        output_folder(out, "--out")
    if is_parts(trajectory):
        cfg, pose = _flight_config(preset, config, controller, board, None)
        fly_parts_cmd(trajectory, cfg, pose, uri=uri, out=out, yes=yes, from_part=from_part,
                      seed=seed, dry_run=dry_run)  # fmt: skip
        return
    intended, strokes_path = intended_strokes(trajectory, strokes)
    cfg, pose = _flight_config(preset, config, controller, board, _xy(landing, "--landing"))
    traj = read_trajectory(trajectory)
    plan = plan_flight(traj, cfg, pose)
    typer.echo(f"plan for {trajectory} on {uri} (controller {cfg.flight.controller}):")
    for line in plan.lines():
        typer.echo(f"  {line}")
    typer.echo(
        f"  metrics: scored against the strokes in {strokes_path}"
        if strokes_path is not None
        else f"  metrics: no --strokes and no strokes.svg beside {trajectory}: scored against "
        "the trajectory's pen-down path (metrics.json: scored_against = trajectory)"
    )
    # a virtual drone starts under the drawing's first point, as draw's simulated flight does
    first = (float(traj.pos[0, 0]), float(traj.pos[0, 1]))
    backend = make_backend(uri, cfg, pose, seed=seed,
                           start_xy=_xy(start, "--start") or first)  # fmt: skip
    if dry_run:
        for line in live_checks(backend, cfg):
            typer.echo(f"  {line}")
        typer.echo("dry run: all checks passed, nothing was armed")
        return
    try:
        result = fly(traj, backend, cfg, out, strokes=intended,
                     on_event=lambda m: typer.echo(f"  {m}"))  # fmt: skip
    except KeyboardInterrupt:
        typer.secho("interrupted before take-off: nothing was flown", fg="yellow", err=True)
        raise typer.Exit(130) from None
    if result.pacing:
        typer.echo(result.pacing.line())
    if (trajectory.parent / "reference.csv").is_file():  # a draw output: was the contact planned?
        from magnasketch.refine.contact import check_flight

        contact = check_flight(out, traj, trajectory.parent / "reference.csv", cfg)
        if contact is not None:
            typer.echo(contact.line())
    if result.skipped_setpoints:
        typer.echo(f"{result.skipped_setpoints} setpoints skipped (the sender fell behind)")
    if result.log_packets_dropped:
        typer.echo(f"{result.log_packets_dropped} log packets lost on the link (see flight.json)")
    if result.status == "landed":
        typer.echo(f"flight completed and landed; log in {out / 'log.csv'}")
        return
    if result.status == "aborted":
        where = "landed" if result.took_off else "did not take off"
        typer.secho(f"flight aborted ({result.reason}); {where}; log kept in {out / 'log.csv'}",
                    fg="yellow", err=True)  # fmt: skip
        raise typer.Exit(1)
    after = (
        "A landing was requested in case it gets through; otherwise the drone's watchdog levels "
        "it out after 0.5 s and stops its motors after 2 s (it then needs a reboot)"
        if result.took_off
        else "The drone had not taken off"
    )
    typer.secho(
        f"error: {result.reason}. {after}; log kept in {out / 'log.csv'}",
        fg="red",
        err=True,
    )
    raise typer.Exit(3)


@app.command("sim-server")
def sim_server_cmd(
    port: int = typer.Option(19850, "--port", help="UDP port (cflib scans 19850-19859)."),
    host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on."),
    board: str | None = BoardOpt,
    controller: str = typer.Option("pid", "--controller", help="Initial onboard controller."),
    start: str | None = typer.Option(None, "--start", help="Start at x,y (board frame)."),
    out: Path | None = typer.Option(
        None,
        "--out",
        "-o",
        help="Write ink.png, commands.jsonl and, for every flight, a run folder flight_NNN/ "
        "(the true log.csv, ink.png, flight.json) here.",
    ),
    strokes: Path | None = typer.Option(
        None, "--strokes", help="A strokes.svg to score every flight against (metrics.json)."
    ),
    drop: float = typer.Option(
        0.0, "--drop", help="Fault: drop this fraction of streamed packets."
    ),
    delay_ms: float = typer.Option(0.0, "--delay-ms", help="Fault: latency added each way (ms)."),
    duration: float = typer.Option(0.0, "--duration", help="Stop after this many s (0: Ctrl-C)."),
    seed: int = typer.Option(0, "--seed", help="Random seed."),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """A virtual Crazyflie speaking CRTP over UDP: connect stock cflib to udp://HOST:PORT."""
    import time

    from magnasketch.crtp.server import VirtualCrazyflieServer
    from magnasketch.errors import UserError
    from magnasketch.flight.simbackend import make_vehicle

    output_folder(out, "--out")
    if strokes is not None and (out is None or not strokes.is_file()):
        why = "no such file" if out is not None else "it needs --out for the flight folders"
        raise UserError(f"--strokes {strokes}: {why}")
    cfg, pose = _flight_config(preset, config, None, board, None)
    if not 0.0 <= drop < 1.0:
        raise UserError(f"--drop {drop}: give a fraction in [0, 1)")
    v = make_vehicle(cfg, seed=seed, controller=controller, noise=cfg.sim.noise,
                     start_xy=_xy(start, "--start") or (0.0, 0.0))  # fmt: skip
    try:
        srv = VirtualCrazyflieServer(v, host=host, port=port, board=pose, drop=drop,
                                     delay_s=delay_ms / 1000, seed=seed, out_dir=out,
                                     strokes=strokes)  # fmt: skip
    except OSError as e:
        raise UserError(
            f"cannot listen on {host}:{port}: {e.strerror}; try another --port"
        ) from None
    srv.start()
    shown = 0
    try:  # from the first line printed: a Ctrl-C right after "listening" still stops cleanly
        typer.echo(f"virtual Crazyflie ({type(v).__name__}) listening on {srv.uri}", err=True)
        t_end = time.monotonic() + duration if duration > 0 else float("inf")
        while time.monotonic() < t_end:
            time.sleep(0.1)
            shown = _report_flights(srv, shown)
    except KeyboardInterrupt:
        pass
    finally:
        srv.stop()
        _report_flights(srv, shown)
        bad = srv.record.motors_off_in_air()
        typer.echo(
            f"served {srv.packets_in} packets in, {srv.packets_out} out "
            f"({srv.log_dropped} log packets dropped, transmit queue full); "
            f"motors-off commands while airborne: {len(bad)}",
            err=True,
        )
        if srv.recorder is not None:
            for line in srv.recorder.errors:
                typer.echo(line, err=True)
            typer.echo(f"recorded {len(srv.recorder.flights)} flights in {out}", err=True)


def _report_flights(srv, shown: int) -> int:  # noqa: ANN001
    """One line per flight the server's recorder finished since ``shown``; the new count."""
    import json

    flights = srv.recorder.flights if srv.recorder is not None else []
    for folder in flights[shown:]:
        try:
            d = json.loads((folder / "flight.json").read_text())
        except (OSError, ValueError):
            continue
        why = f" ({d['reason']})" if d.get("reason") else ""
        typer.echo(f"{folder}: {d['status']}{why}, {d['airborne_s']:.1f} s airborne, "
                   f"{d.get('setpoints', 0)} setpoints", err=True)  # fmt: skip
    return len(flights)


@app.command("calibrate-board")
def calibrate_board_cmd(
    uri: str = typer.Option(..., "--uri", help="The drone, e.g. radio://0/80/2M/E7E7E7E7E7."),
    out: Path = typer.Option(Path("board.toml"), "--out", "-o", help="TOML to write."),
    samples_s: float = typer.Option(1.0, "--average-s", help="Average the estimate this long."),
    grid: int | None = typer.Option(
        None,
        "--grid",
        help="Points per side (default flight.board_grid, 5): 4+ also maps the positioning "
        "error over the board with a cubic, 3 with a quadratic; 2 = the four corners, pose only.",
    ),
    recheck: bool = typer.Option(
        False,
        "--recheck",
        help="Before a flight: measure one marked point (the centre) and move the board of -c "
        "board.toml by what the positioning drifted since it was calibrated (map kept).",
    ),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Measure the board by carrying the drone (level, stylus on the board) over a grid of board
    points: writes its pose and a map of the positioning error as a TOML for --config.

    With --recheck, one point only, right before flying: the positioning moves by a few mm between
    flights, and this takes that shift out."""
    from magnasketch.config import override
    from magnasketch.flight.calibrate import calibrate_board, recheck_board

    output_file(out, "--out", "board.toml")
    cfg = get_config(preset, config)
    if grid is not None:
        cfg = override(cfg, {"flight": {"board_grid": grid}}, "--grid")
    if recheck:
        recheck_board(uri, cfg, out, samples_s=samples_s, prompt=typer.prompt, echo=typer.echo)
        return
    calibrate_board(uri, cfg, out, samples_s=samples_s, prompt=typer.prompt, echo=typer.echo)
