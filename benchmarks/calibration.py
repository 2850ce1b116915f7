"""Calibration: the paper's real flights vs the simulator, per-axis temporal mean error side by side.

Flies the paper's MPC outputs (figure-8 and circle, with and without magnet dynamics) with the stock
PID through the paper's low-level sequence, and its HL baseline on the same waypoints, then prints
the simulated and the real mean |estimate - commanded| per axis (cm) and their ratio.

    .venv/bin/python benchmarks/calibration.py [--seeds 8] [--preset cf21] [--config my.toml]
        [--paper-approach]

What each difference from the defaults is, why, and what was tried and rejected: docs/calibration.md.
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

import numpy as np

from magnasketch.config import iter_fields, load_config, override
from magnasketch.paper.flights import (
    FLIGHTS,
    PAPER_FLIGHTS,
    flight_config,
    fly_paper_flight,
    real_log,
    spatial_mean,
)

PAPER = Path(__file__).resolve().parents[2] / "shared" / "data" / "paper"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--preset", default=None)
    ap.add_argument("--config", default=None)
    ap.add_argument(
        "--paper-approach",
        action="store_true",
        help="take off and approach exactly as the paper's scripts (magnasketch.paper.flights.paper_approach)",
    )
    args = ap.parse_args()
    cfg = load_config(args.preset, args.config)
    # the TOML's [sim] and [paper] settings win over how the paper flew (PAPER_FLIGHTS, jitter)
    toml = tomllib.loads(Path(args.config).read_text()) if args.config else {}
    mine = {sec: toml[sec] for sec in ("sim", "paper") if sec in toml}
    print("parameters (sim and paper sections, as the paper flew; jitter per log below):")
    for sec, name, value, unit, _ in iter_fields(override(override(cfg, PAPER_FLIGHTS), mine)):
        if sec == "paper" or sec == "sim" and (
            name.startswith(("pid_", "thrust", "motor", "lighthouse", "mel", "board"))
        ):  # fmt: skip
            print(f"  {sec}.{name} = {value} {unit}")
    print(f"  model: mass {cfg.model.mass_kg:.5f} kg, contact {cfg.model.contact}, "
          f"magnet {cfg.model.magnet_pull_N} N, mu {cfg.model.friction_mu}, "
          f"rotor drag {cfg.model.rotor_drag_kg_per_rad:.4g} kg/rad")  # fmt: skip
    print()
    hdr = (
        f"{'case':22s} {'real x/y/z (cm)':>16s} {'sim x/y/z (cm)':>16s} {'sim/real':>15s}"
        f" {'z/real per seed':>16s} {'spatial real/sim (mm)':>22s} {'jitter mm, tau ms':>18s}"
    )
    print(hdr)
    print("-" * len(hdr))
    worst = 0.0
    t0 = time.time()
    for flight in FLIGHTS:
        r_err, r_est, refs = real_log(PAPER / flight.log)
        fcfg = flight_config(cfg, flight, PAPER, args.paper_approach, mine)
        runs = [fly_paper_flight(fcfg, flight, PAPER, seed) for seed in range(args.seeds)]
        sims = np.array([r[0] for r in runs])
        s = sims.mean(axis=0)
        ratio = s / r_err
        zr = sims[:, 2] / r_err[2]
        worst = max(worst, float(np.max(np.abs(ratio - 1))))
        sim = fcfg.sim
        jit = sim.lighthouse_jitter_m * np.asarray(sim.lighthouse_jitter_axes)
        f = lambda v: "/".join(f"{100 * x:.2f}" for x in v)  # noqa: E731
        sp = f"{1000 * spatial_mean(r_est, refs):.1f} / {1000 * np.mean([r[1] for r in runs]):.1f}"
        jt = f"{'/'.join(f'{1000 * x:.1f}' for x in jit)} {1000 * sim.lighthouse_jitter_tau_s:.0f}"
        print(
            f"{flight.name:22s} {f(r_err):>16s} {f(s):>16s} "
            f"{'/'.join(f'{x:.2f}' for x in ratio):>15s} {f'{zr.min():.2f}-{zr.max():.2f}':>16s}"
            f" {sp:>22s} {jt:>18s}"
        )
    print()
    print(
        f"worst per-axis deviation |sim/real - 1| = {worst:.2f} (target <= 0.35); "
        f"{args.seeds} seed(s) per case, {time.time() - t0:.0f} s"
    )


if __name__ == "__main__":
    main()
