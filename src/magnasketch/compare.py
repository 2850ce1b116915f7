"""``magnasketch compare``: the paper's experiment, side by side, in the simulator.

Methods, each on the same drawing, the same noise seeds and the same low-level flight sequence:
1. ``hl``: the paper's baseline, one high-level go_to per waypoint at 0.075 m/s;
2. ``mpc-free``: the paper's MPC without magnet dynamics (preset paper-free), streamed to the PID;
3. ``mpc-magnet``: the paper's MPC with its 2 N magnet model (preset paper), streamed to the PID;
4. ``ours``: our default pipeline (the user's preset).
The paper's methods use its timing (evenly spaced points, finite-difference profile); ours uses the
planner's default. Results: comparison.csv (one row per drawing, method and seed), comparison.md
(the paper's table and our spatial metrics), comparison.png (the ink of each method).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.config import Config, preset
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_path, atomic_write_text

EXAMPLES = Path(__file__).resolve().parent / "examples"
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
    from magnasketch.drawing import load_drawing
    from magnasketch.mpc.tracker import track
    from magnasketch.planning.planner import plan
    from magnasketch.sim.sequence import fly_hl_baseline, fly_lowlevel

    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise UserError(f"unknown method(s) {', '.join(bad)}: choose from {', '.join(METHODS)}")
    if seeds < 1:
        raise UserError("--seeds must be at least 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paper_board = dataclasses.replace(cfg, board=preset("paper").board)
    cfg = paper_board
    rows: list[dict[str, Any]] = []
    inks: dict[tuple[str, str], Path] = {}
    total = len(drawings) * len(methods) * seeds
    done = 0
    bar = progress("comparing", total) if progress else contextlib.nullcontext(lambda d, t: None)
    with bar as advance:
        for dname in drawings:
            # the paper's board, so its shapes keep their size, for every method alike
            drawing = load_drawing(drawing_spec(dname), paper_board)
            strokes = list(drawing.strokes)
            for method in methods:
                mcfg = (
                    cfg
                    if method == "ours"
                    else paper_config(
                        "paper" if method == "mpc-magnet" else "paper-free", cfg, dname
                    )
                )
                if method != "ours" and dname in PAPER_TIMED:
                    # the paper drew each test shape as 1000 evenly spaced points, one per 10 ms
                    speed = drawing.pen_down_m / PAPER_DRAWING_S
                    mcfg = dataclasses.replace(
                        mcfg, planning=dataclasses.replace(mcfg.planning, speed_mps=speed)
                    )
                ref = plan(drawing, mcfg).reference
                traj = setpoints = None
                if method != "hl":
                    traj, _ = track(ref, mcfg)
                for seed in range(seeds):
                    run_dir = out / "runs" / dname / method / f"seed{seed}"
                    if method == "hl":
                        res = fly_hl_baseline(cfg, ref, run_dir, seed=seed, strokes=strokes,
                                              vehicle_kwargs=vehicle_kwargs)  # fmt: skip
                        m, log_path, ink = res.metrics, res.log_path, res.ink_path
                    elif method == "ours":
                        if setpoints is None:
                            setpoints = ours_setpoints(traj, ref, cfg)
                        m, log_path, ink = fly_ours(setpoints, strokes, cfg, run_dir, seed,
                                                    vehicle_kwargs)  # fmt: skip
                    else:  # the paper's: its trajectory streamed to the stock PID
                        res = fly_lowlevel(cfg, traj, run_dir, seed=seed, strokes=strokes,
                                           controller="pid", vehicle_kwargs=vehicle_kwargs)  # fmt: skip
                        m, log_path, ink = res.metrics, res.log_path, res.ink_path
                    rows.append(_row(dname, method, seed, m, log_path))
                    inks.setdefault((dname, method), ink)
                    done += 1
                    advance(done, total)
    _write_outputs(out, rows, inks, drawings, methods)
    say(f"wrote {out / 'comparison.md'}, {out / 'comparison.csv'}, {out / 'comparison.png'}")
    return rows


def ours_setpoints(traj: Any, ref: Any, cfg: Config) -> Any:
    """Our default setpoints for ``traj``: compensated for the onboard controller if configured."""
    return ours_setpoints_report(traj, ref, cfg)[0]


def ours_setpoints_report(traj: Any, ref: Any, cfg: Config) -> tuple[Any, Any]:
    """(setpoints, the learning's CompensationReport or None when not compensated)."""
    if cfg.flight.setpoints != "compensated":
        return traj, None
    from magnasketch.compensation import ink_weight, precompensate

    sp, report = precompensate(traj, cfg, controller=cfg.flight.controller,
                          iterations=cfg.flight.compensation_iterations, weight=ink_weight(ref),
                          ink=ref.pos if cfg.flight.learn_tip else None)  # fmt: skip
    return sp, report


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


def _row(drawing: str, method: str, seed: int, m: dict[str, Any], log_path: Path) -> dict[str, Any]:
    from magnasketch.flightlog import MODES, read_flight_log

    te = m.get("temporal_error_mean_m") or {}
    log = read_flight_log(log_path)
    t = log.col("t")
    inking = (log.col("ink") > 0.5) & (log.col("mode") == MODES.index("draw"))
    drawing_s = float(t[inking][-1] - t[inking][0]) if inking.sum() > 1 else math.nan
    return {
        "drawing": drawing,
        "method": method,
        "seed": seed,
        "status": m.get("status", ""),
        "x_cm": 100 * float(te.get("x", math.nan)),
        "y_cm": 100 * float(te.get("y", math.nan)),
        "z_cm": 100 * float(te.get("z", math.nan)),
        "spatial_mean_mm": 1000 * float(m.get("spatial_error_mean_m", math.nan)),
        "spatial_p95_mm": 1000 * float(m.get("spatial_error_p95_m", math.nan)),
        "coverage_pct": 100 * float(m.get("coverage", math.nan)),
        "stray_ink_mm": 1000 * float(m.get("stray_ink_m", math.nan)),
        "drawing_s": drawing_s,
    }


NUMERIC = (
    "x_cm",
    "y_cm",
    "z_cm",
    "spatial_mean_mm",
    "spatial_p95_mm",
    "coverage_pct",
    "stray_ink_mm",
    "drawing_s",
)


def summarize(rows: list[dict[str, Any]], methods: tuple[str, ...]) -> list[dict[str, Any]]:
    """Per method: mean and SD across drawings of the per-drawing means over seeds."""
    out = []
    for method in methods:
        mrows = [r for r in rows if r["method"] == method]
        per_drawing: dict[str, list[dict[str, Any]]] = {}
        for r in mrows:
            per_drawing.setdefault(r["drawing"], []).append(r)
        entry: dict[str, Any] = {"method": method, "drawings": len(per_drawing)}
        for key in NUMERIC:
            means = np.array([np.nanmean([r[key] for r in rs]) for rs in per_drawing.values()])
            entry[key] = float(np.mean(means)) if len(means) else math.nan
            entry[key + "_sd"] = float(np.std(means, ddof=1)) if len(means) > 1 else 0.0
        out.append(entry)
    return out


def _write_outputs(out: Path, rows, inks, drawings, methods) -> None:  # type: ignore[no-untyped-def]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0].keys()))
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.5g}" if isinstance(v, float) else v) for k, v in r.items()})
    atomic_write_text(out / "comparison.csv", buf.getvalue())
    summ = summarize(rows, methods)
    lines = [
        f"# Magnasketch comparison: {', '.join(drawings)} ({len(rows) // max(len(drawings) * len(methods), 1)} seeds)",
        "",
        "Mean absolute temporal error (estimate - commanded position at each setpoint), cm, mean +- SD",
        "across drawings, as in the paper's table:",
        "",
        "| Method | X +- SD (cm) | Y +- SD (cm) | Z +- SD (cm) |",
        "|---|---|---|---|",
    ]
    for s in summ:
        lines.append(
            f"| {s['method']} | "
            + " | ".join(f"{s[k]:.2f} +- {s[k + '_sd']:.2f}" for k in ("x_cm", "y_cm", "z_cm"))
            + " |"
        )
    lines += [
        "",
        "Spatial metrics (ink against the intended strokes):",
        "",
        "| Method | mean (mm) | p95 (mm) | coverage (%) | stray ink (mm) | drawing time (s) |",
        "|---|---|---|---|---|---|",
    ]
    for s in summ:
        lines.append(
            f"| {s['method']} | "
            + " | ".join(
                f"{s[k]:.2f}"
                for k in (
                    "spatial_mean_mm",
                    "spatial_p95_mm",
                    "coverage_pct",
                    "stray_ink_mm",
                    "drawing_s",
                )
            )
            + " |"
        )
    atomic_write_text(out / "comparison.md", "\n".join(lines) + "\n")
    atomic_write_text(out / "comparison.json", json.dumps(summ, indent=1))
    _ink_figure(out / "comparison.png", inks, drawings, methods)


def _ink_figure(path: Path, inks, drawings, methods) -> None:  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    fig, axes = plt.subplots(
        len(drawings),
        len(methods),
        figsize=(3.2 * len(methods), 2.6 * len(drawings)),
        squeeze=False,
    )
    for i, d in enumerate(drawings):
        for j, m in enumerate(methods):
            ax = axes[i][j]
            p = inks.get((d, m))
            if p is not None and Path(p).is_file():
                ax.imshow(Image.open(p))
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(m)
            if j == 0:
                ax.set_ylabel(d)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


__all__ = ["run_compare", "drawing_spec", "summarize", "METHODS", "DRAWINGS"]
