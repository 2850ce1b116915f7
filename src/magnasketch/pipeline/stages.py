"""The stages of ``magnasketch draw``, one function each, sharing a :class:`DrawRun`.

Each cached stage returns what it made (or read back) and its cache key, which the next stage
hashes into its own: strokes -> plan -> optimize -> setpoints -> fly. The report is always redone.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from magnasketch import __version__
from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text
from magnasketch.pipeline.cache import StageCache, input_fingerprint, stage_key

if TYPE_CHECKING:
    from magnasketch.drawing import Drawing
    from magnasketch.reference import Reference
    from magnasketch.trajectory import Trajectory

Say = Callable[[str], None]
Advance = Callable[[int, int], None]
Progress = Callable[[str, int], AbstractContextManager[Advance]]
T = TypeVar("T")

FILES = ("strokes.svg", "preview.png", "reference.csv", "trajectory.csv", "setpoints.csv",
         "log.csv", "ink.png", "metrics.json", "report.html")  # fmt: skip
"""Every file a draw writes into its output folder."""


def _no_progress(stage: str, total: int) -> contextlib.nullcontext[Advance]:
    return contextlib.nullcontext(lambda done, total: None)


@dataclass
class DrawRun:
    """One draw of input ``spec`` into the folder ``out``: the settings, the stage cache, the
    files by name, where lines are printed (``say``) and progress shown (``progress(stage,
    total)`` yields ``advance(done, total)``), and the stages reused so far."""

    spec: str
    cfg: Config
    out: Path
    cache: StageCache
    files: dict[str, Path]
    say: Say
    progress: Progress
    reused: list[str] = field(default_factory=list)

    @classmethod
    def open(
        cls, spec: str, out_dir: str | Path, cfg: Config, say: Say, progress: Progress | None
    ) -> DrawRun:
        """Create the output folder if needed and load its stage cache."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files = {name: out / name for name in FILES}
        return cls(spec, cfg, out, StageCache.load(out), files, say, progress or _no_progress)

    def cached(
        self, stage: str, key: str, files: tuple[str, ...], load: Callable[[], T],
        make: Callable[[], T],
    ) -> T:  # fmt: skip
        """``load()`` (reading ``files`` back) if ``stage`` is fresh for ``key``, else ``make()``
        (writing them) and ``key`` stored."""
        if self.cache.fresh(stage, key, *files):
            value = load()
            self.reused.append(stage)
            return value
        value = make()
        self.cache.store(stage, key)
        return value


def strokes(run: DrawRun) -> tuple[Drawing, list[str], str]:
    """The drawing's strokes (strokes.svg, preview.png): (drawing, notes on the input, key)."""
    from magnasketch.drawing import read_strokes_svg

    cfg = run.cfg
    key = stage_key("strokes", __version__, input_fingerprint(run.spec), asdict(cfg.board),
                    asdict(cfg.drawing))  # fmt: skip
    drawing, notes = run.cached(
        "strokes", key, ("strokes.svg", "preview.png"),
        lambda: (read_strokes_svg(run.files["strokes.svg"]), _read_notes(run)),
        lambda: _new_strokes(run),
    )  # fmt: skip
    for n in notes:
        run.say(f"note: {n}")
    run.say(f"strokes: {len(drawing.strokes)} strokes, {drawing.pen_down_m:.3f} m to draw, "
            f"{drawing.pen_up_m:.3f} m pen-up travel, {drawing.lifts} lifts")  # fmt: skip
    return drawing, notes, key


def _new_strokes(run: DrawRun) -> tuple[Drawing, list[str]]:
    from magnasketch.drawing import load_drawing_notes, write_preview_png, write_strokes_svg

    drawing, notes = load_drawing_notes(run.spec, run.cfg)
    write_strokes_svg(drawing, run.files["strokes.svg"])
    write_preview_png(drawing, run.files["preview.png"])
    atomic_write_text(run.out / NOTES, json.dumps(list(notes)))
    return drawing, notes


NOTES = ".strokes-notes.json"
"""The strokes stage's notes on the input (what was not drawn, scaling), kept for a reuse."""


def _read_notes(run: DrawRun) -> list[str]:
    """The notes stored with reused strokes ([] for a folder written before they were kept)."""
    try:
        notes = json.loads((run.out / NOTES).read_text())
    except (OSError, ValueError):
        return []
    return [str(n) for n in notes] if isinstance(notes, list) else []


def reference(run: DrawRun, drawing: Drawing, strokes_key: str) -> tuple[Reference, str]:
    """The timed reference planned for ``drawing`` (reference.csv): (reference, key)."""
    from magnasketch.reference import read_reference

    key = stage_key("plan", strokes_key, asdict(run.cfg.planning), asdict(run.cfg.board))
    ref = run.cached(
        "plan", key, ("reference.csv",), lambda: read_reference(run.files["reference.csv"]),
        lambda: _new_reference(run, drawing),
    )  # fmt: skip
    run.say(f"plan: {ref.t[-1]:.1f} s, pen down {float((ref.pen > 0.5).sum()) * ref.dt:.1f} s")
    return ref, key


def _new_reference(run: DrawRun, drawing: Drawing) -> Reference:
    from magnasketch.planning.planner import plan
    from magnasketch.reference import write_reference

    ref = plan(drawing, run.cfg).reference
    write_reference(ref, run.files["reference.csv"])
    return ref


def trajectory(
    run: DrawRun, ref: Reference, reference_key: str, horizon: int | None
) -> tuple[Trajectory, str]:
    """The MPC's trajectory tracking ``ref`` (trajectory.csv; ``horizon`` steps, None: the
    configured one): (trajectory, key)."""
    from magnasketch.trajectory import read_trajectory

    cfg = run.cfg
    key = stage_key("optimize", reference_key, asdict(cfg.model), asdict(cfg.mpc), horizon)
    traj = run.cached(
        "optimize", key, ("trajectory.csv",), lambda: read_trajectory(run.files["trajectory.csv"]),
        lambda: _new_trajectory(run, ref, horizon),
    )  # fmt: skip
    return traj, key


def _new_trajectory(run: DrawRun, ref: Reference, horizon: int | None) -> Trajectory:
    from magnasketch.mpc.tracker import track
    from magnasketch.trajectory import write_trajectory

    with run.progress("optimising", len(ref)) as advance:
        traj, summary = track(ref, run.cfg, horizon=horizon, progress=advance)
    write_trajectory(traj, run.files["trajectory.csv"])
    run.say(
        f"optimize: model tracks the reference within {summary.pos_err_mean_m * 1e3:.2f} mm "
        f"(mean), QP per step {summary.solve_median_s * 1e3:.3f} ms, {summary.total_s:.2f} s"
    )
    return traj


def setpoints(
    run: DrawRun, traj: Trajectory, ref: Reference, trajectory_key: str
) -> tuple[Trajectory, str]:
    """The setpoints the onboard controller is sent: ``traj`` compensated for it (learned in the
    simulator, setpoints.csv) if ``cfg.flight.setpoints`` says so, else ``traj``: (setpoints, key)."""
    from magnasketch.trajectory import read_trajectory

    cfg, fc = run.cfg, run.cfg.flight
    # the learning flies the whole flight sequence with cfg.flight (gains it writes, speeds, hold)
    key = stage_key("setpoints", trajectory_key, asdict(fc), asdict(cfg.sim), asdict(cfg.model))
    if fc.setpoints != "compensated":
        return traj, key
    sp = run.cached(
        "setpoints", key, ("setpoints.csv",), lambda: read_trajectory(run.files["setpoints.csv"]),
        lambda: _new_setpoints(run, traj, ref),
    )  # fmt: skip
    return sp, key


def _new_setpoints(run: DrawRun, traj: Trajectory, ref: Reference) -> Trajectory:
    from magnasketch.compensation import flight_setpoints
    from magnasketch.trajectory import write_trajectory

    with run.progress("learning setpoints", run.cfg.flight.compensation_iterations + 1) as advance:
        sp, report = flight_setpoints(traj, ref, run.cfg, progress=advance)
    write_trajectory(sp, run.files["setpoints.csv"])
    for line in report.lines() if report is not None else []:
        run.say(line)
    return sp


def flight(
    run: DrawRun, setpoints: Trajectory, drawing: Drawing, setpoints_key: str, uri: str, seed: int
) -> dict[str, Any]:
    """Fly ``setpoints`` on ``uri`` (log.csv, ink.png, metrics.json; a simulated flight with
    noise ``seed`` is cached, a real one never): the flight's metrics ({} if none were written)."""
    cfg = run.cfg
    key = stage_key("fly", setpoints_key, uri, seed, asdict(cfg.sim), asdict(cfg.flight),
                    asdict(cfg.model))  # fmt: skip
    if uri == "sim://" and run.cache.fresh("fly", key, "log.csv", "ink.png", "metrics.json"):
        run.reused.append("fly")
    else:
        run.cache.drop("fly")
        _fly(run, setpoints, drawing, uri, seed)
        if uri == "sim://":
            run.cache.store("fly", key)
    f = run.files["metrics.json"]
    return json.loads(f.read_text()) if f.is_file() else {}


def _fly(run: DrawRun, setpoints: Trajectory, drawing: Drawing, uri: str, seed: int) -> None:
    from magnasketch.board import BoardPose
    from magnasketch.flight.run import fly, make_backend

    cfg, n = run.cfg, len(setpoints)
    board = BoardPose.from_config(cfg.flight)
    start = (float(setpoints.pos[0, 0]), float(setpoints.pos[0, 1]))
    backend = make_backend(uri, cfg, board, seed=seed, start_xy=start)
    with run.progress("flying", n) as advance:
        result = fly(setpoints, backend, cfg, run.out, strokes=list(drawing.strokes),
                     on_event=lambda e: None)  # fmt: skip
        advance(n, n)
    run.say(f"fly ({uri}): {result.status}{' - ' + result.reason if result.reason else ''}")
    if (run.out / "reference.csv").is_file():
        from magnasketch.refine.contact import check_flight

        contact = check_flight(run.out, setpoints, run.out / "reference.csv", cfg)
        if contact is not None:
            run.say(contact.line())
    if result.status != "landed":
        raise UserError(
            f"flight ended early: {result.reason or result.status}; the log so far is in "
            f"{run.out / 'log.csv'}"
        )


def report(
    run: DrawRun, drawing: Drawing, ref: Reference, setpoints: Trajectory, metrics: dict[str, Any],
    notes: Sequence[str] = (),
) -> None:
    """report.html from the files above (cheap, so always redone); ``notes``: what the strokes
    stage could not draw, shown as warnings."""
    from magnasketch.flightlog import read_flight_log
    from magnasketch.model.equilibrium import in_contact
    from magnasketch.results.report import write_report

    cfg, files = run.cfg, run.files
    extent = metrics.get("ink_extent_m")
    write_report(
        run.out,
        drawing=drawing,
        reference=ref,
        trajectory=setpoints,
        log=read_flight_log(files["log.csv"]) if files["log.csv"].is_file() else None,
        metrics=metrics,
        ink_png=files["ink.png"] if files["ink.png"].is_file() else None,
        ink_extent_m=extent if isinstance(extent, list) else None,
        hover_u=float(in_contact(cfg.model, cfg.planning.preload_m)[1][0]),
        u_bounds=(cfg.model.u_min, cfg.model.u_max),
        title=f"Magnasketch: {run.spec}",
        cfg=cfg.results,
        drawing_notes=notes,
    )
