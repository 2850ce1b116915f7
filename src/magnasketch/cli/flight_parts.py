"""``fly OUT/``: a draw folder of a drawing in parts, flown part by part (see docs/battery.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from magnasketch.errors import UserError


def is_parts(target: Path) -> bool:
    """Does ``target`` (fly's TRAJECTORY argument) name a drawing in parts: a draw folder with
    ``parts/manifest.json``, its ``parts/`` folder or the manifest itself? UserError for a
    ``setpoints.csv`` or ``trajectory.csv`` that is missing because its folder is in parts."""
    from magnasketch.flight.parts import MANIFEST

    if target.is_dir():
        return True
    if target.name == MANIFEST:
        return True
    if not target.exists() and (target.parent / "parts" / MANIFEST).is_file():
        raise UserError(f"{target} does not exist: {target.parent} is a drawing in parts, one per "
                        f"battery; fly it with 'magnasketch fly {target.parent}'")  # fmt: skip
    return False


def fly_parts_cmd(target: Path, cfg: Any, pose: Any, *, uri: str, out: Path, yes: bool,
                  from_part: int, seed: int, dry_run: bool) -> None:  # fmt: skip
    """Fly every part of ``target`` from ``from_part`` on into ``out/part_K/`` (and ``out/log.csv``,
    ``ink.png``, ``metrics.json`` for the whole), asking before each battery unless ``yes``."""
    from magnasketch.drawing import read_strokes_svg
    from magnasketch.fileio import atomic_write_text
    from magnasketch.flight.parts import (
        MANIFEST,
        fly_parts,
        join_logs,
        parking_config,
        read_manifest,
    )
    from magnasketch.flight.run import json_default, live_checks, make_backend, plan_flight
    from magnasketch.planning.battery import BatteryModel
    from magnasketch.results.parts_metrics import whole_metrics

    flights, man = read_manifest(target)
    found = target / MANIFEST if (target / MANIFEST).is_file() else target / "parts" / MANIFEST
    draw_dir = (found if target.is_dir() else target).parent.parent
    if not 1 <= from_part <= len(flights):
        raise UserError(f"--from-part {from_part}: there are only {len(flights)} parts (1..{len(flights)})")
    pcfg = parking_config(cfg)
    battery = BatteryModel.from_config(cfg)
    typer.echo(f"{len(flights)} parts, one battery each ({battery.line()}):")
    for f in flights:  # every part's static checks before anything flies
        plan = plan_flight(f.setpoints, pcfg, pose)
        typer.echo(f"  part {f.index}: {f.flight_s / 60:.1f} min, {len(f.setpoints)} setpoints; "
                   + "; ".join(plan.lines()[:1]))  # fmt: skip
    backend = make_backend(uri, cfg, pose, seed=seed, start_xy=tuple(cfg.battery.parking_xy_m))
    if dry_run:
        for line in live_checks(backend, pcfg):
            typer.echo(f"  {line}")
        typer.echo("dry run: every part passed the checks; nothing was armed")
        return
    for f in flights:
        f.folder = out / f"part_{f.index}"

    def ask(q: str) -> bool:
        return True if yes else typer.confirm(q, default=True)

    try:
        results = fly_parts(flights, backend, cfg, ask=ask, say=typer.echo, first=from_part,
                            on_event=lambda m: typer.echo(f"  {m}"))  # fmt: skip
    except KeyboardInterrupt:
        typer.secho("interrupted on the ground: nothing more was flown", fg="yellow", err=True)
        raise typer.Exit(130) from None
    flown = [f for f in flights if f.index >= from_part][: len(results)]
    if not flown:
        raise typer.Exit(1)
    join_logs([f.folder for f in flown], out / "log.csv")
    backend.write_ink(out / "ink.png", out / "log.csv")
    st = draw_dir / "strokes.svg"
    strokes = read_strokes_svg(st).strokes if st.is_file() else [s for f in flown for s in f.strokes or []]
    m = whole_metrics(out / "log.csv", strokes, flown, results, battery.share)
    m["manifest"] = str(man.get("version", 1))
    atomic_write_text(out / "metrics.json", json.dumps(m, indent=2, default=json_default) + "\n")
    if len(results) == len(flights) - from_part + 1 and all(r.status == "landed" for r in results):
        typer.echo(f"all {len(flights)} parts flown and landed; logs in {out}")
        return
    raise typer.Exit(1)
