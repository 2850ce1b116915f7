"""Calibration: the paper's real flights vs the simulator, per-axis temporal mean error side by side.

Flies the paper's MPC outputs (figure-8 and circle, with and without magnet dynamics) with the stock
PID through the paper's low-level sequence, and its HL baseline on the same waypoints, then prints
the simulated and the real mean |estimate - commanded| per axis (cm) and their ratio.

    .venv/bin/python benchmarks/calibration.py [--seeds 3] [--preset cf21] [--config my.toml]

Findings (defaults of ``[sim]``; stock CF2 gains, nothing fitted to the error sizes):
- The temporal error is lag: the PID drops the setpoint's velocity and acceleration, so the
  drone trails the reference by ~1/Kp_pos + 1/(g Kp_vel) ~ 0.7 s (sim), the same order as the real
  logs (best-fit lag 0.5-0.7 s).
- The real low-level streaming loop ran slower than 100 Hz: the real lag measured in *rows* is
  ~0.73x the simulated one at 100 Hz for figure-8 x and both circle axes (~13.3 ms per row);
  this script sets ``sim.ll_loop_overhead_s = 0.0033`` for that host (the HL rows match with 0;
  the default 0 is a host that streams at a true 100 Hz).
- Stylus friction (mu 0.08 on ~0.03-0.09 N) adds ~30% to the xy error; a stronger magnet or more
  friction raises x and y together.
- z: every setpoint-mode change resets the PIDs and thrustBase (36000) is below this heavier
  drone's hover PWM (~42500 with the CF2.0 motor curve), so the drone sags onto its stylus after
  the HL -> low-level handover; in contact the soft z loop (~0.6 N/m proportional vs a 20 N/m arm)
  leaves the Lighthouse bias visible as z error. The sim z errors are 0.5-1x the real ones.
- Not explained: the real figure-8 y error (0.65x in sim). The real drone lags 15-22 rows more in y
  than in x on the figure-8 (LL and HL) and shows gain > 1 at the figure's 2nd harmonic (the y
  motion), i.e. an underdamped response the sim does not have; estimate delay, motor lag, velocity
  filtering, friction and magnet pull do not reproduce it without breaking the circle.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from magnasketch.config import iter_fields, load_config, override
from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.reference import Reference, read_reference
from magnasketch.sim.sequence import fly_hl_baseline, fly_lowlevel
from magnasketch.trajectory import read_trajectory

PAPER = Path(__file__).resolve().parents[2] / "shared" / "data" / "paper"
PAPER_HOST_OVERHEAD_S = 0.0033  # the paper's streaming loop: ~13.3 ms per row (see Findings)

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


def real_errors(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean |error| per axis (m), estimates (N, 3), references (N, 3)) in the log frame."""
    d = np.genfromtxt(path, delimiter=",", names=True)
    a = np.column_stack([d[n] for n in d.dtype.names])
    return np.abs(a[:, 3:6]).mean(axis=0), a[:, 0:3], a[:, 0:3] - a[:, 3:6]


def spatial_mean(est: np.ndarray, ref: np.ndarray) -> float:
    """Mean xy distance from each estimate to the reference polyline (m), like the README's."""
    from scipy.spatial import cKDTree

    from magnasketch.results.metrics import _densify

    pts, _ = _densify(ref[:, :2], 0.0002)
    return float(cKDTree(pts).query(est[:, :2])[0].mean())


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
    if cfg.sim.ll_loop_overhead_s == 0.0:  # the paper's host loop, unless the config sets one
        cfg = override(cfg, {"sim": {"ll_loop_overhead_s": PAPER_HOST_OVERHEAD_S}})
    print("parameters (sim section):")
    for sec, name, value, unit, _ in iter_fields(cfg):
        if sec == "sim" and (
            name.startswith(("pid_", "thrust", "motor", "lighthouse", "seq", "hl", "ll", "mel"))
        ):
            print(f"  {sec}.{name} = {value} {unit}")
    print(f"  model: mass {cfg.model.mass_kg:.5f} kg, contact {cfg.model.contact}, "
          f"magnet {cfg.model.magnet_pull_N} N, mu {cfg.model.friction_mu}")  # fmt: skip
    print()
    hdr = (
        f"{'case':22s} {'real x/y/z (cm)':>16s} {'sim x/y/z (cm)':>16s} {'sim/real':>15s}"
        f" {'spatial real/sim (mm)':>22s}"
    )
    print(hdr)
    print("-" * len(hdr))
    worst = 0.0
    t0 = time.time()
    for name, kind, inp, real in CASES:
        r_err, r_est, refs = real_errors(PAPER / real)
        r_sp = spatial_mean(r_est, refs)
        sims, spat = [], []
        for seed in range(args.seeds):
            with tempfile.TemporaryDirectory() as tmp:
                if kind == "ll":
                    res = fly_lowlevel(cfg, read_trajectory(PAPER / inp), tmp, seed=seed)
                else:
                    if inp is not None:
                        ref = read_reference(PAPER / inp)
                    else:  # waypoints not released: the logged references, moved to the board
                        ref = reference_from_points(refs - refs[0])
                    res = fly_hl_baseline(cfg, ref, tmp, seed=seed)
                log = read_flight_log(Path(tmp) / "log.csv")
            draw = log.col("mode") == MODES.index("draw")
            spat.append(
                spatial_mean(log.cols("est_x", "est_y")[draw], log.cols("sp_x", "sp_y")[draw])
            )
            te = res.metrics["temporal_error_mean_m"]
            assert isinstance(te, dict)
            sims.append([te["x"], te["y"], te["z"]])
        s = np.mean(np.array(sims, float), axis=0)
        ratio = s / r_err
        worst = max(worst, float(np.max(np.abs(ratio - 1))))
        f = lambda v: "/".join(f"{100 * x:.2f}" for x in v)  # noqa: E731
        sp = f"{1000 * r_sp:.1f} / {1000 * np.mean(spat):.1f}"
        print(
            f"{name:22s} {f(r_err):>16s} {f(s):>16s} {'/'.join(f'{x:.2f}' for x in ratio):>15s}"
            f" {sp:>22s}"
        )
    print()
    print(
        f"worst per-axis deviation |sim/real - 1| = {worst:.2f} (target <= 0.35); "
        f"{args.seeds} seed(s) per case, {time.time() - t0:.0f} s"
    )


if __name__ == "__main__":
    main()
