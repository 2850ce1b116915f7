"""Our drawing under the roll/pitch attitude-estimate error, with the firmware's Mellinger gains
and with stiffer ones the flight can write (``flight.mellinger_xy_gains``, ``mellinger_att_gains``).

    python benchmarks/disturbance.py [--seeds 2] [--drawings circle,cat,text:hi] [--att 0,0.5]

For each drawing (on the paper's board) and gain set, the setpoints are learned once (noise-free
simulator, the same gains) and flown with Lighthouse noise and ``sim.attitude_error_deg`` = each
``--att`` value (tau ``sim.attitude_error_tau_s``), seeds 0..n-1. Prints as-placed spatial mean and
coverage, aligned (best rigid fit) spatial mean and coverage: mean over seeds, mm and %.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

from magnasketch.compensation import flight_setpoints
from magnasketch.config import load_config, override, preset
from magnasketch.drawing import load_drawing
from magnasketch.mpc.tracker import track
from magnasketch.paper.comparison import drawing_spec, fly_ours
from magnasketch.planning.planner import plan

GAINS = {
    "before": {"mellinger_xy_gains": [], "mellinger_att_gains": []},  # the drone's (stock)
    "after": {"mellinger_xy_gains": [2.0, 0.45, 1.0, 0.02],  # docs/disturbance.md
              "mellinger_att_gains": [140000.0, 20000.0]},
}
KEYS = ("spatial_error_mean_m", "coverage", "aligned_spatial_error_mean_m", "aligned_coverage")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--drawings", default="circle,cat,text:hi")
    ap.add_argument("--att", default="0,0.5", help="attitude error SDs (deg), comma-separated")
    ap.add_argument("--gains", default="before,after")
    args = ap.parse_args()
    print(f"{'drawing':10s} {'gains':6s} {'att':>4s} | {'mean mm':>7s} {'cov %':>6s} | "
          f"{'aligned mm':>10s} {'al. cov %':>9s}")  # fmt: skip
    for name in args.drawings.split(","):
        for label in args.gains.split(","):
            cfg = override(load_config(), {"flight": GAINS[label]})
            cfg = dataclasses.replace(cfg, board=preset("paper").board)
            drawing = load_drawing(drawing_spec(name), cfg)
            ref = plan(drawing, cfg).reference
            traj, _ = track(ref, cfg)
            sp, _ = flight_setpoints(traj, ref, cfg)
            for att in map(float, args.att.split(",")):
                fly_cfg = override(cfg, {"sim": {"attitude_error_deg": att}})
                rows = []
                for seed in range(args.seeds):
                    with tempfile.TemporaryDirectory() as tmp:
                        m = fly_ours(sp, list(drawing.strokes), fly_cfg, Path(tmp), seed)[0]
                    rows.append([float(m[k]) for k in KEYS])
                r = np.mean(rows, axis=0)
                print(f"{name:10s} {label:6s} {att:4.2f} | {r[0] * 1e3:7.2f} {r[1] * 100:6.1f} | "
                      f"{r[2] * 1e3:10.2f} {r[3] * 100:9.1f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
