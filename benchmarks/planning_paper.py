"""Drawing time and speed of our planned references against the paper's timing and the HL baseline.

Prints, from one run, for the paper's figure-8, circle and cloud (shared/data/paper/waypoints):
the paper's own timing (one point per 0.01 s), the HL baseline (one go_to per waypoint at
0.075 m/s), our acceleration-limited planner at several settings and the paper's two profiles.
'draw s' is pen-down time (ours includes one 0.2 s touch-down dwell); 'total s' adds the hover
holds, lowering and lifting. Same as `magnasketch bench planning`.

Run: .venv/bin/python benchmarks/planning_paper.py [PAPER_WAYPOINTS_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from magnasketch.config import load_config
from magnasketch.paper.plans import format_rows, paper_comparison

DEFAULT_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "paper" / "waypoints"

if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_DIR
    cfg = load_config()
    p = cfg.planning
    print(f"planning defaults: speed {p.speed_mps} m/s, accel {p.accel_mps2} m/s^2, dt {p.dt_s} s")
    print(format_rows(paper_comparison(folder, cfg)))
