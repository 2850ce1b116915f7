"""Calibration against the paper's real flight logs (per-axis temporal mean error within 35%).

The figure-8 low-level y error is the known gap (the real drone lagged more in y than in x; the
symmetric firmware cannot): see benchmarks/calibration.py for every log side by side.
"""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.reference import read_reference
from magnasketch.sim.sequence import fly_hl_baseline, fly_lowlevel
from magnasketch.trajectory import read_trajectory


def real_mean_abs(path) -> np.ndarray:
    d = np.genfromtxt(path, delimiter=",", skip_header=1)
    return np.abs(d[:, 3:6]).mean(axis=0)


# how the paper's flights differed from the defaults (benchmarks/calibration.py, Findings)
PAPER_HOST = {
    "sim": {
        "pid_reset_on_mode_change": False,
        "seq_hold_height_m": 0.018,
        "seq_goto_speed_mps": 0.075,
    }
}


def test_circle_lowlevel_matches_real_flight(paper_dir, tmp_path):
    traj = read_trajectory(paper_dir / "mpc_outputs/output_circleFD_4board_MAGNET.csv")
    res = fly_lowlevel(load_config(overrides=PAPER_HOST), traj, tmp_path, seed=0)
    te = res.metrics["temporal_error_mean_m"]
    real = real_mean_abs(paper_dir / "flight_logs/ll_commander/circle_magnet.csv")
    assert te["x"] == pytest.approx(real[0], rel=0.35)
    assert te["y"] == pytest.approx(real[1], rel=0.35)
    assert te["z"] < 0.01


def test_figure8_hl_baseline_matches_real_flight(paper_dir, tmp_path):
    ref = read_reference(paper_dir / "waypoints/hl_f8_FD_newstart.csv")
    res = fly_hl_baseline(load_config(overrides=PAPER_HOST), ref, tmp_path, seed=0)
    te = res.metrics["temporal_error_mean_m"]
    real = real_mean_abs(paper_dir / "flight_logs/hl_commander/results_f8.csv")
    assert te["x"] == pytest.approx(real[0], rel=0.35)
    assert te["y"] == pytest.approx(real[1], rel=0.35)
    # and the HL baseline beats the low-level PID on the same figure, as on the real drone
    ll = fly_lowlevel(
        load_config(overrides=PAPER_HOST),
        read_trajectory(paper_dir / "mpc_outputs/output_fig8FD_4board_MAGNET.csv"),
        tmp_path / "ll",
        seed=0,
    ).metrics["temporal_error_mean_m"]
    assert ll["x"] > te["x"] and ll["y"] > te["y"]
