"""Small synthetic flights for the results tests (no simulator needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from magnasketch.drawing.model import Drawing
from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES, FlightLogWriter, read_flight_log
from magnasketch.reference import Reference
from magnasketch.trajectory import Trajectory

R = 0.08  # circle radius (m)
COL = {n: i for i, n in enumerate(FLIGHTLOG_HEADER)}


def circle(n: int = 200) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi, n)
    return np.column_stack([R * np.cos(th), R * np.sin(th)])


def drawing() -> Drawing:
    return Drawing(strokes=(circle(),), board_size_m=(0.40, 0.30))


def write_synthetic_log(path: Path, lag_s: float = 0.2, seed: int = 0) -> Path:
    """takeoff 1 s -> descend 1 s -> draw a circle 6 s (est lags by ``lag_s``) -> lift -> land."""
    rng = np.random.default_rng(seed)
    dt = 0.01
    rows = []
    t = 0.0

    def add(mode: str, sp: np.ndarray, true: np.ndarray, ink: bool, force: float) -> None:
        nonlocal t
        r = [float("nan")] * len(FLIGHTLOG_HEADER)
        r[COL["t"]], r[COL["mode"]] = t, MODES.index(mode)
        r[COL["sp_x"] : COL["sp_z"] + 1] = sp
        r[COL["sp_vx"] : COL["sp_vz"] + 1] = (0.0, 0.0, 0.0)
        est = true + rng.normal(0, 0.0007, 3)
        r[COL["est_x"] : COL["est_z"] + 1] = est
        r[COL["est_vx"] : COL["est_vz"] + 1] = (0.0, 0.0, 0.0)
        r[COL["true_x"] : COL["true_z"] + 1] = true
        tilt = 0.03 * np.sin(3 * t)
        r[COL["true_qw"] : COL["true_qz"] + 1] = (np.cos(tilt / 2), np.sin(tilt / 2), 0.0, 0.0)
        r[COL["roll_deg"]], r[COL["pitch_deg"]], r[COL["yaw_deg"]] = np.degrees(tilt), 0.0, 0.0
        r[COL["m1"] : COL["m4"] + 1] = (0.6, 0.6, 0.6, 0.6)
        r[COL["vbat"]] = 3.9
        r[COL["normal_force_N"]] = force
        r[COL["tip_x"] : COL["tip_z"] + 1] = (true[0], true[1], min(true[2], 0.0))
        r[COL["ink"]] = 1.0 if ink else 0.0
        rows.append(r)
        t += dt

    start = np.array([R, 0.0, 0.0])
    for s in np.linspace(0, 1, 100):
        p = start + [0, 0, 0.1 * s]
        add("takeoff", p, p, False, 0.0)
    for s in np.linspace(1, 0, 100):
        p = start + [0, 0, 0.1 * s]
        add("descend", p, p, False, 0.0)
    n = 600
    th = np.linspace(0, 2 * np.pi, n)
    th_true = np.clip(th - 2 * np.pi * lag_s / 6.0, 0, None)
    for a, b in zip(th, th_true, strict=True):
        sp = np.array([R * np.cos(a), R * np.sin(a), 0.0])
        true = np.array([R * np.cos(b), R * np.sin(b), -0.001])
        add("draw", sp, true, True, 0.05)
    for s in np.linspace(0, 1, 50):
        p = start + [0, 0, 0.05 * s]
        add("lift", p, p, False, 0.0)
    for _ in range(20):
        add("landed", start + [0, 0, 0.05], start + [0, 0, 0.05], False, 0.0)
    with FlightLogWriter(path) as w:
        for r in rows:
            w.write(r)
    return path


def synthetic_log(tmp: Path):
    return read_flight_log(write_synthetic_log(tmp / "log.csv"))


def synthetic_reference_and_trajectory() -> tuple[Reference, Trajectory]:
    """A 4 s circle reference and a 'trajectory' that lags it slightly, with hover-ish inputs."""
    dt = 0.01
    t = np.arange(0, 4, dt)
    w = 2 * np.pi / 4
    pos = np.column_stack([R * np.cos(w * t), R * np.sin(w * t), np.zeros_like(t)])
    vel = np.column_stack([-R * w * np.sin(w * t), R * w * np.cos(w * t), np.zeros_like(t)])
    acc = np.gradient(vel, dt, axis=0)
    ref = Reference(t, pos, vel, acc, np.zeros_like(t), np.ones_like(t))
    x = np.zeros((len(t), 13))
    x[:, 0:3] = np.roll(pos, 3, axis=0)
    tilt = 0.02 * np.sin(w * t)
    x[:, 3], x[:, 4] = np.cos(tilt / 2), np.sin(tilt / 2)
    x[:, 7:10] = vel
    x[:, 10] = np.gradient(tilt, dt)
    u = 0.55 + 0.02 * np.column_stack([np.sin(w * t + k) for k in range(4)])
    return ref, Trajectory(t=t, x=x, acc=acc, u=u)
