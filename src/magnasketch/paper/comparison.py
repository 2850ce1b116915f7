"""``magnasketch compare``: the paper's experiment, side by side, in the simulator.

Methods, each on the same drawing and the same noise seeds; the paper's flown the paper's way (the
flight sequence's paper profiles), ours with our flight sequence:
1. ``hl``: the paper's baseline, one high-level go_to per waypoint at 0.075 m/s;
2. ``mpc-free``: the paper's MPC without magnet dynamics (preset paper-free), streamed to the PID;
3. ``mpc-magnet``: the paper's MPC with its 2 N magnet model (preset paper), streamed to the PID;
4. ``ours``: our default pipeline (the user's preset).
The paper's methods use its timing (evenly spaced points, finite-difference profile); ours uses the
planner's default. Results: :mod:`magnasketch.paper.comparison_report`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.config import Config, preset
from magnasketch.errors import UserError
from magnasketch.paper.comparison_report import firmware, summarize, write_outputs

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
DRAWINGS = {
    "figure8": "shape:figure8",
    "circle": "shape:circle",
    "cloud": str(EXAMPLES / "cloud.csv"),
    "cat": str(EXAMPLES / "cat.svg"),
}
METHODS = ("hl", "mpc-free", "mpc-magnet", "ours")
PAPER_HORIZON = {"figure8": 75, "circle": 75}
PAPER_TIMED = ("figure8", "circle", "cloud")
PAPER_DRAWING_S = 10.0


def drawing_spec(name: str) -> str:
    """A drawing name of the paper's experiment (figure8, circle, cloud, cat) or any input spec."""
    return DRAWINGS.get(name, name)


def paper_config(name: str, user: Config, drawing: str) -> Config:
    """The paper's preset ``name`` with its horizon for ``drawing``, its timing profile (its own
    speed, whatever ours is) and board; the user's drawing, simulator and flight settings."""
    base = preset(name)
    horizon = PAPER_HORIZON.get(drawing, 20)
    return dataclasses.replace(
        base,
        mpc=dataclasses.replace(base.mpc, horizon=horizon),
        planning=dataclasses.replace(base.planning, profile="finite-difference"),
        drawing=user.drawing,
        sim=user.sim,
        flight=user.flight,
    )


@dataclass
class Prepared:
    """One method made ready for one drawing: what every seed then flies."""

    drawing: str
    method: str
    strokes: list[np.ndarray]
    flown: Any
    """The reference (``hl``), the paper's MPC trajectory, or our setpoints."""


def method_config(method: str, cfg: Config, dname: str, pen_down_m: float) -> Config:
    """The configuration ``method`` plans ``dname`` with: ours is ``cfg``; the paper's methods
    use its presets, and for its test shapes its timing (1000 evenly spaced points, 10 ms apart)."""
    if method == "ours":
        return cfg
    mcfg = paper_config("paper" if method == "mpc-magnet" else "paper-free", cfg, dname)
    if dname not in PAPER_TIMED:
        return mcfg
    speed = pen_down_m / PAPER_DRAWING_S
    return dataclasses.replace(mcfg, planning=dataclasses.replace(mcfg.planning, speed_mps=speed))


def prepare(dname: str, method: str, cfg: Config) -> Prepared:
    """Load, plan and optimise ``dname`` for ``method`` on the paper's board (so its shapes keep
    their size, for every method alike)."""
    from magnasketch.compensation import flight_setpoints
    from magnasketch.drawing import load_drawing
    from magnasketch.mpc.tracker import track
    from magnasketch.planning.planner import plan

    drawing = load_drawing(drawing_spec(dname), cfg)
    mcfg = method_config(method, cfg, dname, drawing.pen_down_m)
    ref = plan(drawing, mcfg).reference
    if method == "hl":
        return Prepared(dname, method, list(drawing.strokes), ref)
    traj, _ = track(ref, mcfg)
    flown = flight_setpoints(traj, ref, cfg)[0] if method == "ours" else traj
    return Prepared(dname, method, list(drawing.strokes), flown)


def fly_method(prep: Prepared, cfg: Config, run_dir: Path, seed: int,
               vehicle_kwargs: dict[str, Any] | None) -> tuple[dict[str, Any], Path, Path]:  # fmt: skip
    """Fly one seed of a prepared method: the paper's methods the paper's way (its HL baseline,
    or its trajectory streamed to the stock PID, on the firmware it flew), ours with our sequence
    on the current firmware; (metrics, log, ink)."""
    if prep.method == "ours":
        return fly_ours(prep.flown, prep.strokes, cfg, run_dir, seed, vehicle_kwargs)
    from magnasketch.paper.fly import fly_paper, on_paper_firmware

    res = fly_paper(on_paper_firmware(cfg), prep.flown, run_dir, seed=seed, strokes=prep.strokes,
                    controller="pid", vehicle_kwargs=vehicle_kwargs)  # fmt: skip
    return res.metrics, res.log_path, res.ink_path


def run_compare(
    drawings: list[str],
    out_dir: str | Path,
    cfg: Config,
    *,
    seeds: int = 3,
    methods: tuple[str, ...] = METHODS,
    vehicle_kwargs: dict[str, Any] | None = None,
    say: Callable[[str], None] = print,
    progress: Callable[[str, int], Any] | None = None,
) -> list[dict[str, Any]]:
    """Run every method on every drawing for ``seeds`` seeds; write the comparison files."""
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise UserError(f"unknown method(s) {', '.join(bad)}: choose from {', '.join(METHODS)}")
    if seeds < 1:
        raise UserError("--seeds must be at least 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = dataclasses.replace(cfg, board=preset("paper").board)
    rows: list[dict[str, Any]] = []
    inks: dict[tuple[str, str], Path] = {}
    total = len(drawings) * len(methods) * seeds
    bar = progress("comparing", total) if progress else contextlib.nullcontext(lambda d, t: None)
    with bar as advance:
        for dname, method in itertools.product(drawings, methods):
            prep = prepare(dname, method, cfg)
            for seed in range(seeds):
                run_dir = out / "runs" / dname / method / f"seed{seed}"
                m, log_path, ink = fly_method(prep, cfg, run_dir, seed, vehicle_kwargs)
                rows.append(_row(dname, method, seed, m, log_path))
                inks.setdefault((dname, method), ink)
                advance(len(rows), total)
    write_outputs(out, rows, inks, drawings, methods)
    say(f"wrote {out / 'comparison.md'}, {out / 'comparison.csv'}, {out / 'comparison.png'}")
    return rows


def fly_ours(traj: Any, strokes: list[np.ndarray], cfg: Config, run_dir: Path, seed: int,
             vehicle_kwargs: dict[str, Any] | None = None,
             online: Any = None) -> tuple[dict[str, Any], Path, Path]:  # fmt: skip
    """Fly with our flight sequence on the simulator; (metrics, log path, ink path)."""
    from magnasketch.board import BoardPose
    from magnasketch.flight.run import fly, make_backend

    start = (float(traj.pos[0, 0]), float(traj.pos[0, 1]))
    backend = make_backend("sim://", cfg, BoardPose(), seed=seed, start_xy=start,
                           vehicle_kwargs=vehicle_kwargs)  # fmt: skip
    fly(traj, backend, cfg, run_dir, strokes=strokes, online=online)
    m = json.loads((Path(run_dir) / "metrics.json").read_text())
    return m, Path(run_dir) / "log.csv", Path(run_dir) / "ink.png"


def inking_time_s(log_path: Path) -> float:
    """How long a flight drew (s): from the first to the last inked sample of its drawing phase
    (NaN if it inked fewer than two)."""
    from magnasketch.flightlog import MODES, read_flight_log

    log = read_flight_log(log_path)
    t = log.col("t")
    inking = (log.col("ink") > 0.5) & (log.col("mode") == MODES.index("draw"))
    return float(t[inking][-1] - t[inking][0]) if inking.sum() > 1 else math.nan


def _row(drawing: str, method: str, seed: int, m: dict[str, Any], log_path: Path) -> dict[str, Any]:
    te = m.get("temporal_error_mean_m") or {}
    return {
        "drawing": drawing,
        "method": method,
        "seed": seed,
        "firmware": firmware(method),
        "status": m.get("status", ""),
        "x_cm": 100 * float(te.get("x", math.nan)),
        "y_cm": 100 * float(te.get("y", math.nan)),
        "z_cm": 100 * float(te.get("z", math.nan)),
        "spatial_mean_mm": 1000 * float(m.get("spatial_error_mean_m", math.nan)),
        "spatial_p95_mm": 1000 * float(m.get("spatial_error_p95_m", math.nan)),
        "coverage_pct": 100 * float(m.get("coverage", math.nan)),
        "stray_ink_mm": 1000 * float(m.get("stray_ink_m", math.nan)),
        "drawing_s": inking_time_s(log_path),
    }


__all__ = ["run_compare", "drawing_spec", "summarize", "METHODS", "DRAWINGS"]
