"""How well the MPC can follow each speed profile: ours (acceleration-limited, junction-deviation
corners) against the paper's finite-difference and inverse-curvature timing, same drawings.

For each drawing and profile, prints the drawing time, the reference's peak acceleration, and
the optimiser's position error against that reference (mean and max, mm), with the ratio of
the mean error to ours, all from one run.

Run: .venv/bin/python benchmarks/planning_tracking.py
"""

from __future__ import annotations

from magnasketch.config import load_config
from magnasketch.drawing import load_drawing
from magnasketch.mpc.tracker import track
from magnasketch.planning import plan

DRAWINGS = ["shape:star", "shape:figure8", "text:Hi"]
PROFILES = ["trapezoid", "finite-difference", "inverse-curvature"]


def main() -> None:
    cfg = load_config()
    head = f"{'drawing':15s} {'profile':18s} {'time s':>7s} {'a_max':>6s} {'err mean mm':>11s} {'err max mm':>10s} {'x ours':>7s}"
    print(head)
    print("-" * len(head))
    for spec in DRAWINGS:
        drawing = load_drawing(spec, cfg)
        base = None
        for prof in PROFILES:
            result = plan(drawing, cfg, prof)
            _, summary = track(result.reference, cfg)
            mean_mm, max_mm = 1e3 * summary.pos_err_mean_m, 1e3 * summary.pos_err_max_m
            base = base or mean_mm
            print(
                f"{spec:15s} {prof:18s} {result.summary.duration_s:7.2f} "
                f"{result.summary.max_accel_mps2:6.2f} {mean_mm:11.2f} {max_mm:10.2f} "
                f"{mean_mm / base:7.2f}"
            )


if __name__ == "__main__":
    main()
