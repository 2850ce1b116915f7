"""Calibration: the paper's real flights vs the simulator, per-axis temporal mean error side by side.

Flies the paper's MPC outputs (figure-8 and circle, with and without magnet dynamics) with the stock
PID through the paper's low-level sequence, and its HL baseline on the same waypoints, then prints
the simulated and the real mean |estimate - commanded| per axis (cm) and their ratio.

    .venv/bin/python benchmarks/calibration.py [--seeds 3] [--preset cf21] [--config my.toml]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from magnasketch.config import iter_fields, load_config
from magnasketch.reference import Reference, read_reference
from magnasketch.sim.sequence import fly_hl_baseline, fly_lowlevel
from magnasketch.trajectory import read_trajectory

PAPER = Path(__file__).resolve().parents[2] / "shared" / "data" / "paper"

# (name, kind, input file, real log, offset of the log frame from the board frame)
CASES = [
    ("figure-8 LL magnet", "ll", "mpc_outputs/output_fig8FD_4board_MAGNET.csv",
     "flight_logs/ll_commander/figure8_magnet.csv"),
    ("figure-8 LL no-magnet", "ll", "mpc_outputs/output_fig8FD_4board.csv",
     "flight_logs/ll_commander/figure8_no_magnet.csv"),
    ("circle LL magnet", "ll", "mpc_outputs/output_circleFD_4board_MAGNET.csv",
     "flight_logs/ll_commander/circle_magnet.csv"),
    ("circle LL no-magnet", "ll", "mpc_outputs/output_circleFD_4board.csv",
     "flight_logs/ll_commander/circle_no_magnet.csv"),
    ("figure-8 HL", "hl", "waypoints/hl_f8_FD_newstart.csv", "flight_logs/hl_commander/results_f8.csv"),
    ("circle HL", "hl", None, "flight_logs/hl_commander/circle_results.csv"),
]  # fmt: skip


def real_errors(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(mean |error| per axis (m), references (N, 3) in the log frame)."""
    d = np.genfromtxt(path, delimiter=",", names=True)
    a = np.column_stack([d[n] for n in d.dtype.names])
    return np.abs(a[:, 3:6]).mean(axis=0), a[:, 0:3] - a[:, 3:6]


def reference_from_points(pts: np.ndarray) -> Reference:
    """A Reference through ``pts`` (board frame), 0.01 s apart (only positions are used)."""
    n = len(pts)
    z = np.zeros((n, 3))
    return Reference(np.arange(n) * 0.01, pts, z, z, np.zeros(n), np.ones(n))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--preset", default=None)
    ap.add_argument("--config", default=None)
    args = ap.parse_args()
    cfg = load_config(args.preset, args.config)
    print("parameters (sim section):")
    for sec, name, value, unit, _ in iter_fields(cfg):
        if sec == "sim" and (
            name.startswith(("pid_", "thrust", "motor", "lighthouse", "seq", "hl"))
        ):
            print(f"  {sec}.{name} = {value} {unit}")
    print(f"  model: mass {cfg.model.mass_kg:.5f} kg, contact {cfg.model.contact}, "
          f"magnet {cfg.model.magnet_pull_N} N, mu {cfg.model.friction_mu}")  # fmt: skip
    print()
    hdr = f"{'case':24s} {'real x/y/z (cm)':>20s} {'sim x/y/z (cm)':>20s} {'sim/real':>18s}"
    print(hdr)
    print("-" * len(hdr))
    worst = 0.0
    t0 = time.time()
    for name, kind, inp, real in CASES:
        r_err, refs = real_errors(PAPER / real)
        sims = []
        for seed in range(args.seeds):
            with tempfile.TemporaryDirectory() as tmp:
                if kind == "ll":
                    res = fly_lowlevel(cfg, read_trajectory(PAPER / inp), tmp, seed=seed)
                else:
                    if inp is not None:
                        ref = read_reference(PAPER / inp)
                    else:  # waypoints not released: the logged references, board frame
                        pts = refs - refs[0] + np.array([0.0, 0.0, 0.0])
                        pts[:, 2] = refs[:, 2] - refs[0, 2]
                        ref = reference_from_points(pts)
                    res = fly_hl_baseline(cfg, ref, tmp, seed=seed)
            te = res.metrics["temporal_error_mean_m"]
            assert isinstance(te, dict)
            sims.append([te["x"], te["y"], te["z"]])
        s = np.mean(np.array(sims, float), axis=0)
        ratio = s / r_err
        worst = max(worst, float(np.max(np.abs(ratio - 1))))
        f = lambda v: "/".join(f"{100 * x:.2f}" for x in v)  # noqa: E731
        print(f"{name:24s} {f(r_err):>20s} {f(s):>20s} {'/'.join(f'{x:.2f}' for x in ratio):>18s}")
    print()
    print(f"worst per-axis deviation |sim/real - 1| = {worst:.2f} (target <= 0.35); "
          f"{args.seeds} seed(s) per case, {time.time() - t0:.0f} s")  # fmt: skip


if __name__ == "__main__":
    main()
