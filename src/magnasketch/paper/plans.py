"""Our planned timing against the paper's waypoint files and its high-level-commander baseline.

For each of the paper's figure-8, circle and cloud files (one point per 0.01 s step, ~1000 points,
10 s) the rows are: the paper itself (speed and acceleration implied by its positions; its velocity
columns are ~10x smaller than that), the HL baseline (one ``go_to`` per waypoint at 0.075 m/s, so
path length / 0.075 s), and our planner on the same points in the paper's frame (geometry
unchanged) with several settings and the paper's two profiles.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.config import Config
from magnasketch.planning.inputs import strokes_from_reference
from magnasketch.planning.planner import plan
from magnasketch.reference import read_reference

PAPER_FILES = {
    "figure-8": "f8_FD_newstart.csv",
    "circle": "circle_FD.csv",
    "cloud": "cloud_curve.csv",
}
HL_SPEED_MPS = 0.075


@dataclass(frozen=True)
class Row:
    """One timing of one shape: draw_s is pen-down time, total_s the whole reference (s)."""

    shape: str
    what: str
    draw_s: float
    total_s: float
    max_speed_mps: float
    max_accel_mps2: float
    paper_s: float
    plan_ms: float = float("nan")


def paper_comparison(folder: str | Path, cfg: Config) -> list[Row]:
    """Rows for each paper file found in ``folder`` (the paper's ``waypoints/``)."""
    folder = Path(folder)
    rows: list[Row] = []
    for shape, fname in PAPER_FILES.items():
        if not (folder / fname).is_file():
            continue
        ref = read_reference(folder / fname)
        dt = ref.dt
        step = np.linalg.norm(np.diff(ref.pos, axis=0), axis=1)
        length = float(step.sum())
        paper_s = len(ref) * dt
        v_paper = float(step.max() / dt)
        a_paper = float((np.linalg.norm(np.diff(ref.pos, 2, axis=0), axis=1) / dt**2).max())
        nan = float("nan")
        rows.append(
            Row(
                shape,
                f"paper: {len(ref)} pts x {dt:g} s",
                paper_s,
                paper_s,
                v_paper,
                a_paper,
                paper_s,
            )
        )
        v_col = float(np.linalg.norm(ref.vel, axis=1).max())
        rows.append(Row(shape, "paper's velocity column", nan, nan, v_col, nan, paper_s))
        rows.append(
            Row(
                shape,
                f"HL go_to per waypoint {HL_SPEED_MPS} m/s",
                length / HL_SPEED_MPS,
                nan,
                HL_SPEED_MPS,
                nan,
                paper_s,
            )
        )
        drawing = strokes_from_reference(ref)
        p = cfg.planning
        variants = [
            (f"ours trapezoid {p.speed_mps:g} m/s", "trapezoid", {}),
            (f"ours trapezoid {v_paper:.2f} m/s (paper peak)", "trapezoid", {"speed_mps": v_paper}),
            ("ours trapezoid 0.2 m/s, 1 m/s^2", "trapezoid", {"speed_mps": 0.2, "accel_mps2": 1.0}),
            (f"paper FD profile {p.speed_mps:g} m/s", "finite-difference", {}),
            (f"paper inverse-curvature {p.speed_mps:g} m/s", "inverse-curvature", {}),
        ]
        for label, prof, kw in variants:
            t0 = time.perf_counter()
            s = plan(drawing, cfg, prof, check_board=False, **kw).summary
            ms = 1e3 * (time.perf_counter() - t0)
            rows.append(
                Row(
                    shape,
                    label,
                    s.pen_down_s,
                    s.duration_s,
                    s.max_speed_mps,
                    s.max_accel_mps2,
                    paper_s,
                    ms,
                )
            )
    return rows


def format_rows(rows: list[Row]) -> str:
    """A plain-text table; 'x paper' is draw time over the paper's time."""
    head = (
        f"{'shape':9s} {'what':38s} {'draw s':>7s} {'total s':>7s} {'v_max':>6s} "
        f"{'a_max':>6s} {'x paper':>7s} {'plan ms':>7s}"
    )
    out = [head, "-" * len(head)]

    def f(v: float, spec: str) -> str:
        return format(v, spec) if np.isfinite(v) else " " * len(format(0.0, spec))

    for r in rows:
        out.append(
            f"{r.shape:9s} {r.what:38s} {f(r.draw_s, '7.2f')} {f(r.total_s, '7.2f')} "
            f"{f(r.max_speed_mps, '6.3f')} {f(r.max_accel_mps2, '6.2f')} "
            f"{f(r.draw_s / r.paper_s, '7.2f')} {f(r.plan_ms, '7.1f')}"
        )
    return "\n".join(out)
