"""``magnasketch draw`` as a library call: strokes -> plan -> optimise -> fly -> report.

Every stage writes its file into the output folder. A small cache file (``.stages.json``) records, per
stage, a key hashed from the stage's inputs (the input file's bytes or the spec string, the settings
the stage reads, the upstream stage's key); a re-run with an unchanged key and its file present
reuses the file and says so.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from magnasketch import __version__
from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text

CACHE = ".stages.json"
Say = Callable[[str], None]


def _hash(*parts: Any) -> str:
    h = hashlib.sha256()
    for p in parts:
        if isinstance(p, bytes):
            h.update(p)
        else:
            h.update(json.dumps(p, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def input_fingerprint(spec: str) -> Any:
    """What identifies an input: a file's bytes, or the spec string itself."""
    p = Path(spec)
    if ":" not in spec.split("/")[0] or p.exists():
        if not p.is_file():
            raise UserError(
                f"input {spec} not found: give an SVG, PNG/JPEG or CSV path, text:... or shape:..."
            )
        return p.read_bytes()
    return spec


@dataclass
class StageCache:
    """Per-stage keys stored in the output folder."""

    folder: Path
    keys: dict[str, str] = field(default_factory=dict)

    @classmethod
    def load(cls, folder: Path) -> StageCache:
        f = folder / CACHE
        try:
            keys = json.loads(f.read_text()) if f.is_file() else {}
        except (OSError, json.JSONDecodeError):
            keys = {}
        return cls(folder, keys if isinstance(keys, dict) else {})

    def fresh(self, stage: str, key: str, *files: str) -> bool:
        return self.keys.get(stage) == key and all((self.folder / f).is_file() for f in files)

    def store(self, stage: str, key: str) -> None:
        self.keys[stage] = key
        atomic_write_text(self.folder / CACHE, json.dumps(self.keys, indent=1))

    def drop(self, stage: str) -> None:
        self.keys.pop(stage, None)


@dataclass
class DrawResult:
    """Where the files are and the headline numbers."""

    out_dir: Path
    files: dict[str, Path]
    metrics: dict[str, Any]
    reused: list[str]
    notes: list[str]


def run_draw(
    spec: str,
    out_dir: str | Path,
    cfg: Config,
    *,
    uri: str = "sim://",
    seed: int = 0,
    horizon: int | None = None,
    say: Say = print,
    progress: Callable[[str, int], Any] | None = None,
) -> DrawResult:
    """Run every stage for input ``spec`` into ``out_dir`` (see the module docstring).

    ``uri``: ``sim://`` flies the built-in simulator through the same flight sequence a real drone
    uses; any cflib URI (radio://, usb://, udp://) flies that drone. ``progress(stage, total)`` returns
    a context manager yielding ``advance(done, total)`` (see :func:`magnasketch.progress.stage`).
    """
    from magnasketch.drawing import (
        load_drawing_notes,
        read_strokes_svg,
        write_preview_png,
        write_strokes_svg,
    )
    from magnasketch.mpc.tracker import track
    from magnasketch.planning.planner import plan
    from magnasketch.reference import read_reference, write_reference
    from magnasketch.trajectory import read_trajectory, write_trajectory

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cache = StageCache.load(out)
    asd = dataclasses.asdict
    files = {
        name: out / name
        for name in ("strokes.svg", "preview.png", "reference.csv", "trajectory.csv",
                     "setpoints.csv", "log.csv", "ink.png", "metrics.json", "report.html")
    }  # fmt: skip
    reused: list[str] = []
    notes: list[str] = []
    prog = progress or _no_progress

    # 1. strokes
    k1 = _hash("strokes", __version__, input_fingerprint(spec), asd(cfg.board), asd(cfg.drawing))
    if cache.fresh("strokes", k1, "strokes.svg", "preview.png"):
        drawing = read_strokes_svg(files["strokes.svg"])
        reused.append("strokes")
    else:
        drawing, notes = load_drawing_notes(spec, cfg)
        write_strokes_svg(drawing, files["strokes.svg"])
        write_preview_png(drawing, files["preview.png"])
        cache.store("strokes", k1)
    for n in notes:
        say(f"note: {n}")
    say(f"strokes: {len(drawing.strokes)} strokes, {drawing.pen_down_m:.3f} m to draw, "
        f"{drawing.pen_up_m:.3f} m pen-up travel, {drawing.lifts} lifts")  # fmt: skip

    # 2. plan
    k2 = _hash("plan", k1, asd(cfg.planning), asd(cfg.board))
    if cache.fresh("plan", k2, "reference.csv"):
        ref = read_reference(files["reference.csv"])
        reused.append("plan")
    else:
        p = plan(drawing, cfg)
        ref = p.reference
        write_reference(ref, files["reference.csv"])
        cache.store("plan", k2)
    say(f"plan: {ref.t[-1]:.1f} s, pen down {float((ref.pen > 0.5).sum()) * ref.dt:.1f} s")

    # 3. optimise
    k3 = _hash("optimize", k2, asd(cfg.model), asd(cfg.mpc), horizon)
    if cache.fresh("optimize", k3, "trajectory.csv"):
        traj = read_trajectory(files["trajectory.csv"])
        reused.append("optimize")
    else:
        with prog("optimising", len(ref)) as advance:
            traj, summary = track(ref, cfg, horizon=horizon, progress=advance)
        write_trajectory(traj, files["trajectory.csv"])
        cache.store("optimize", k3)
        say(
            f"optimize: model tracks the reference within {summary.pos_err_mean_m * 1e3:.2f} mm "
            f"(mean), QP per step {summary.solve_median_s * 1e3:.3f} ms, {summary.total_s:.2f} s"
        )

    # 4. setpoints the onboard controller will follow (learned in the simulator)
    fc = cfg.flight
    k_sp = _hash("setpoints", k3, fc.setpoints, fc.controller, fc.compensation_iterations,
                 fc.learn_tip, asd(cfg.sim), asd(cfg.model))  # fmt: skip
    if fc.setpoints == "compensated":
        if cache.fresh("setpoints", k_sp, "setpoints.csv"):
            traj = read_trajectory(files["setpoints.csv"])
            reused.append("setpoints")
        else:
            from magnasketch.compensation import ink_weight, precompensate

            weight = ink_weight(ref)
            with prog("learning setpoints", fc.compensation_iterations + 1) as advance:
                traj, comp = precompensate(
                    traj, cfg, controller=fc.controller,
                    iterations=fc.compensation_iterations, weight=weight, progress=advance,
                    ink=ref.pos if fc.learn_tip else None,
                )  # fmt: skip
            write_trajectory(traj, files["setpoints.csv"])
            cache.store("setpoints", k_sp)
            for line in comp.lines():
                say(line)

    # 5. fly
    k4 = _hash("fly", k_sp, uri, seed, asd(cfg.sim), asd(cfg.flight), asd(cfg.model))
    if uri == "sim://" and cache.fresh("fly", k4, "log.csv", "ink.png", "metrics.json"):
        reused.append("fly")
    else:
        cache.drop("fly")
        _fly(traj, drawing, cfg, out, uri, seed, say, prog)
        if uri == "sim://":
            cache.store("fly", k4)
    metrics = (
        json.loads(files["metrics.json"].read_text()) if files["metrics.json"].is_file() else {}
    )

    # 6. report (cheap to redo; always reflects the files above)
    from magnasketch.flightlog import read_flight_log
    from magnasketch.model.equilibrium import in_contact
    from magnasketch.results.report import write_report

    log = read_flight_log(files["log.csv"]) if files["log.csv"].is_file() else None
    write_report(
        out,
        drawing=drawing,
        reference=ref,
        trajectory=traj,
        log=log,
        metrics=metrics,
        ink_png=files["ink.png"] if files["ink.png"].is_file() else None,
        ink_extent_m=metrics.get("ink_extent_m")
        if isinstance(metrics.get("ink_extent_m"), list)
        else None,
        hover_u=float(in_contact(cfg.model, cfg.planning.preload_m)[1][0]),
        u_bounds=(cfg.model.u_min, cfg.model.u_max),
        title=f"Magnasketch: {spec}",
        cfg=cfg.results,
    )
    if reused:
        say(f"reused unchanged stages: {', '.join(reused)} (delete {out / CACHE} to redo them)")
    return DrawResult(out, files, metrics, reused, notes)


def _fly(traj, drawing, cfg: Config, out: Path, uri: str, seed: int, say: Say, prog) -> None:  # type: ignore[no-untyped-def]
    from magnasketch.board import BoardPose
    from magnasketch.flight.run import fly, make_backend

    board = BoardPose.from_config(cfg.flight)
    start = (float(traj.pos[0, 0]), float(traj.pos[0, 1]))
    backend = make_backend(uri, cfg, board, seed=seed, start_xy=start)
    with prog("flying", len(traj)) as advance:
        result = fly(traj, backend, cfg, out, strokes=list(drawing.strokes),
                     on_event=lambda e: None)  # fmt: skip
        advance(len(traj), len(traj))
    say(f"fly ({uri}): {result.status}{' - ' + result.reason if result.reason else ''}")
    if result.status != "landed":
        raise UserError(
            f"flight ended early: {result.reason or result.status}; the log so far is in {out / 'log.csv'}"
        )


def _no_progress(stage: str, total: int) -> contextlib.nullcontext[Callable[[int, int], None]]:
    return contextlib.nullcontext(lambda done, total: None)
