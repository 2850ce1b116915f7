"""``run_draw``: every stage of ``magnasketch draw`` in order, with the output folder's stage cache."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from magnasketch.config import Config
from magnasketch.pipeline import stages
from magnasketch.pipeline.cache import CACHE
from magnasketch.pipeline.stages import DrawRun, Say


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
    ask: Callable[[str], bool] | None = None,
) -> DrawResult:
    """Run every stage for input ``spec`` into ``out_dir`` (see :mod:`magnasketch.pipeline`).

    ``uri``: ``sim://`` flies the built-in simulator through the same flight sequence a real drone
    uses; any cflib URI (radio://, usb://, udp://) flies that drone. ``progress(stage, total)`` returns
    a context manager yielding ``advance(done, total)`` (see :func:`magnasketch.progress.stage`).
    A drawing longer than a battery is drawn in parts (:mod:`magnasketch.pipeline.parts`);
    ``ask(question)`` is asked before each part after the first on a real drone (the simulator
    swaps its battery itself).
    """
    from magnasketch.pipeline import parts

    run = DrawRun.open(spec, out_dir, cfg, say, progress)
    drawing, notes, strokes_key = stages.strokes(run)
    battery = parts.check_battery(run, drawing)
    ref, reference_key = stages.reference(run, drawing, strokes_key)
    pp = parts.split(run, drawing, battery)
    if len(pp.parts) > 1:
        metrics = parts.run_parts(run, pp, drawing, notes, strokes_key, ref, uri=uri, seed=seed,
                                  horizon=horizon, ask=ask)  # fmt: skip
        return _done(run, metrics, notes, say)
    traj, trajectory_key = stages.trajectory(run, ref, reference_key, horizon)
    setpoints, setpoints_key = stages.setpoints(run, traj, ref, trajectory_key)
    metrics = stages.flight(run, setpoints, drawing, setpoints_key, uri, seed)
    stages.report(run, drawing, ref, setpoints, metrics, notes)
    return _done(run, metrics, notes, say)


def _done(run: DrawRun, metrics: dict[str, Any], notes: list[str], say: Say) -> DrawResult:
    if run.reused:
        say(
            f"reused unchanged stages: {', '.join(run.reused)} (delete {run.out / CACHE} to redo them)"
        )
    return DrawResult(run.out, run.files, metrics, run.reused, notes)
