"""Fly a drawing in parts, one battery each, with every single flight's safety.

Each part is one ordinary flight (:func:`magnasketch.flight.run.fly`: pre-flight refusal, the
estimator reset and settle, battery and supervisor checks, landing on Ctrl-C, an exception, low
battery, a lost fix or link, never motors-off in the air, the log flushed as it flies), taking
off from and landing at the parking spot ``battery.parking_xy_m`` (board frame, off the board).
Between parts the drone is on the ground with its motors stopped: the user is asked to put a
charged battery in (``ask``; the simulator swaps it itself, to full charge) and the next part
takes off, its estimator checked again by its own pre-flight, and resumes where the last one
stopped. A part that does not land normally stops the sequence: nothing after it is flown.

A parts folder (``OUT/parts/``) holds ``manifest.json`` and ``part_K/`` with ``setpoints.csv``
(the part's learned setpoints) and ``strokes.svg``; each flight writes its ``log.csv``,
``flight.json``, ``ink.png`` and ``metrics.json`` into its part's folder (see docs/battery.md).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.flight.backend import Backend
from magnasketch.flight.result import FlightResult
from magnasketch.trajectory import Trajectory

MANIFEST = "manifest.json"
"""The parts file in ``OUT/parts/``."""


@dataclass
class PartFlight:
    """One part to fly: its folder, setpoints (board frame) and strokes (for its metrics)."""

    index: int
    folder: Path
    setpoints: Trajectory
    strokes: list[np.ndarray] | None
    flight_s: float = 0.0


def parking_config(cfg: Config) -> Config:
    """``cfg`` landing at the parking spot (``battery.parking_xy_m``) whatever the take-off point;
    UserError if that spot is on the board (landing there would leave ink)."""
    x, y = cfg.battery.parking_xy_m
    if abs(x) < cfg.board.width_m / 2 and abs(y) < cfg.board.height_m / 2:
        raise UserError(
            f"battery.parking_xy_m = ({x:g}, {y:g}) m is on the {cfg.board.width_m:g} x "
            f"{cfg.board.height_m:g} m board: put the parking spot off the board"
        )
    fc = dataclasses.replace(cfg.flight, land_at_takeoff=False, landing_xy_m=(float(x), float(y)))
    return dataclasses.replace(cfg, flight=fc)


def check_resume(backend: Backend, cfg: Config, landed_xy: np.ndarray) -> str:
    """Before a part after a battery swap, on the ground: connect, reset the estimator and wait
    for its fix, and check that the drone is where the last part landed it, ``landed_xy`` (board
    frame, m; within ``battery.resume_tolerance_m``): a positioning system or a board that moved
    since the last part, or a drone put back elsewhere, would not resume the drawing where it
    stopped. Returns the line to print; UserError (one line) otherwise."""
    from magnasketch.flight.preflight import wait_estimator
    from magnasketch.flight.run import telemetry_tick

    backend.connect()
    try:
        tick = telemetry_tick(backend, cfg,
                              "no telemetry from the drone after the battery swap: check the link")  # fmt: skip

        tel = wait_estimator(backend, cfg, tick)
    finally:
        backend.close()
    off = float(np.linalg.norm(tel.pos[:2] - np.asarray(landed_xy, float)))
    tol = cfg.battery.resume_tolerance_m
    if not off <= tol:
        raise UserError(
            f"after the swap the drone is estimated {off * 1e3:.0f} mm from where it landed "
            f"(battery.resume_tolerance_m = {tol * 1e3:.0f} mm): put it back there, or "
            "re-check the board (calibrate-board --recheck) and fly the rest with --from-part"
        )
    return f"estimator converged, the drone is {off * 1e3:.0f} mm from where it landed"


def landed_at(log_csv: Path) -> np.ndarray | None:
    """The last estimated position (board frame xy, m) in a part's log, None without one."""
    from magnasketch.flightlog import read_flight_log

    try:
        xy = read_flight_log(log_csv).cols("est_x", "est_y")
    except UserError:
        return None
    ok = np.all(np.isfinite(xy), axis=1)
    return xy[ok][-1] if ok.any() else None


def read_manifest(path: Path) -> tuple[list[PartFlight], dict]:
    """The parts listed in ``path`` (a draw folder, its ``parts/`` or ``parts/manifest.json``)."""
    from magnasketch.drawing import read_strokes_svg
    from magnasketch.trajectory import read_trajectory

    p = Path(path)
    if p.is_dir():
        p = p / MANIFEST if (p / MANIFEST).is_file() else p / "parts" / MANIFEST
    if not p.is_file():
        raise UserError(f"{path}: no parts/{MANIFEST}: give a draw folder of a drawing in parts")
    try:
        man = json.loads(p.read_text())
        rows = man["parts"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise UserError(f"{p}: not a parts manifest ({e}); redo the draw") from None
    parts = []
    for r in rows:
        folder = p.parent / str(r["folder"])
        sp = folder / str(r.get("setpoints", "setpoints.csv"))
        if not sp.is_file():
            raise UserError(f"{sp} is missing: redo the draw")
        st = folder / "strokes.svg"
        strokes = [np.asarray(s, float) for s in read_strokes_svg(st).strokes] if st.is_file() else None
        parts.append(PartFlight(int(r["index"]), folder, read_trajectory(sp), strokes,
                                float(r.get("flight_s", 0.0))))  # fmt: skip
    return parts, man


def fly_parts(
    parts: list[PartFlight],
    backend: Backend,
    cfg: Config,
    *,
    ask: Callable[[str], bool] | None = None,
    say: Callable[[str], None] = print,
    first: int = 1,
    on_event: Callable[[str], None] | None = None,
) -> list[FlightResult]:
    """Fly ``parts`` from part ``first`` on, in order, with ``backend`` (one drone, one board).
    ``ask(question)`` before every part after the first flown (True: go on; None: always go on).
    Returns the results of the parts flown; stops at the first that does not land normally
    or that the user declines."""
    from magnasketch.flight.run import fly

    cfg = parking_config(cfg)
    todo = [p for p in parts if p.index >= first]
    if not todo:
        raise UserError(f"--from-part {first}: there are only {len(parts)} parts")
    results: list[FlightResult] = []
    for k, part in enumerate(todo):
        if k > 0:
            q = (f"part {todo[k - 1].index} of {len(parts)} landed at the parking spot. Put a "
                 f"charged battery in and leave the drone there; fly part {part.index} "
                 f"({part.flight_s / 60:.1f} min)?")  # fmt: skip
            if ask is not None and not ask(q):
                say(f"stopped before part {part.index}: fly it later with --from-part {part.index}")
                break
            swap = getattr(backend, "swap_battery", None)
            if callable(swap):
                swap()
                say("simulator: battery swapped (full charge)")
            landed = landed_at(todo[k - 1].folder / "log.csv")
            if landed is not None:
                say(f"part {part.index}: " + check_resume(backend, cfg, landed))
        say(f"part {part.index} of {len(parts)}: flying {part.folder}")
        result = fly(part.setpoints, backend, cfg, part.folder, strokes=part.strokes,
                     on_event=on_event or (lambda m: None))  # fmt: skip
        results.append(result)
        say(f"part {part.index}: {result.status}" + (f" - {result.reason}" if result.reason else ""))
        if result.status != "landed":
            say(f"stopped: part {part.index} did not land normally; once the cause is fixed, "
                f"fly the rest with --from-part {part.index}")  # fmt: skip
            break
    return results


def join_logs(folders: list[Path], out_csv: Path, gap_s: float = 0.01) -> None:
    """Concatenate the parts' ``log.csv`` files into ``out_csv`` (atomically), each part's time
    shifted to start ``gap_s`` (s; default one log period, the swap itself is not timed) after
    the previous one ended."""
    from magnasketch.fileio import atomic_write_text

    lines: list[str] = []
    offset = 0.0
    for f in folders:
        path = f / "log.csv"
        if not path.is_file():
            continue
        rows = path.read_text(encoding="utf-8").splitlines()
        if not rows:
            continue
        if not lines:
            lines.append(rows[0])
        last = offset
        for ln in rows[1:]:
            t, _, rest = ln.partition(",")
            try:
                tv = float(t) + offset
            except ValueError:
                break
            lines.append(f"{tv:.4f},{rest}")
            last = tv
        offset = last + gap_s
    atomic_write_text(out_csv, "\n".join(lines) + "\n")
