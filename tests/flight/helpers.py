"""Small trajectories for flight tests (board frame, SI units)."""

from __future__ import annotations

import numpy as np

from magnasketch.trajectory import Trajectory


def figure8(duration_s: float = 4.0, a_m: float = 0.08, dt_s: float = 0.01) -> Trajectory:
    """A pen-down figure-8 (Lissajous 1:2) centred on the board, level attitude."""
    t = np.arange(0.0, duration_s + 1e-9, dt_s)
    w = 2 * np.pi / duration_s
    pos = np.column_stack([a_m * np.sin(w * t), 0.5 * a_m * np.sin(2 * w * t), np.zeros_like(t)])
    vel = np.column_stack([a_m * w * np.cos(w * t), a_m * w * np.cos(2 * w * t), np.zeros_like(t)])
    acc = np.column_stack(
        [-a_m * w**2 * np.sin(w * t), -2 * a_m * w**2 * np.sin(2 * w * t), np.zeros_like(t)]
    )
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    x = np.column_stack([pos, quat, vel, np.zeros((len(t), 3))])
    return Trajectory(t=t, x=x, acc=acc, u=np.full((len(t), 4), 0.5))


def with_pos(traj: Trajectory, pos: np.ndarray) -> Trajectory:
    """``traj`` with its positions replaced."""
    x = traj.x.copy()
    x[:, 0:3] = pos
    return Trajectory(t=traj.t, x=x, acc=traj.acc, u=traj.u)


def fast_config(preset: str = "cf21", **flight: object):  # noqa: ANN201
    """The configuration with short high-level phases, for tests that fly in real time."""
    from magnasketch.config import load_config

    base = {
        "takeoff_height_m": 0.12,
        "settle_s": 0.15,
        "hold_s": 0.3,
        "goto_speed_mps": 0.4,
        "descend_speed_mps": 0.1,
        "approach_height_m": 0.03,
        "land_speed_mps": 0.4,
        "lift_height_m": 0.04,
    }
    base.update(flight)
    return load_config(preset, overrides={"flight": base})


def phases(log) -> list[str]:  # noqa: ANN001
    """The flight phases a log went through, in order, each once per stretch."""
    from magnasketch.flightlog import MODES

    out: list[str] = []
    for m in log.col("mode").astype(int):
        if not out or out[-1] != MODES[m]:
            out.append(MODES[m])
    return out
