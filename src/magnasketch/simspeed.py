"""Simulator speed and memory measurements (shared by ``benchmarks/sim_speed.py`` and
``magnasketch bench sim``): real-time factors measured side by side in one run."""

from __future__ import annotations

import resource
import tempfile
import time
from collections.abc import Callable

import numpy as np

from magnasketch.config import Config
from magnasketch.paper.fly import fly_paper
from magnasketch.sim.vehicle import VirtualCrazyflie
from magnasketch.trajectory import Trajectory


def rss_mb() -> float:
    """Current resident set size (MB), from /proc."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * resource.getpagesize() / 1e6


def vehicle_loop_speed(cfg: Config, controller: str, seconds: float = 15.0) -> float:
    """Simulated seconds per wall-clock second for the bare vehicle at 100 Hz commands."""
    cf = VirtualCrazyflie(cfg, controller=controller)
    cf.advance(0.02)  # load the numba cache outside the timing
    cf.hl_takeoff(0.3, 2.0)
    t0 = time.perf_counter()
    for k in range(int(seconds / 0.01)):
        if k > 300:
            cf.setpoint_position(0.05 * np.sin(k * 0.01), 0.0, 0.3, 0.0)
        cf.advance(0.01)
        cf.estimate()
    return seconds / (time.perf_counter() - t0)


def circle_trajectory(n: int, r: float = 0.1, period_s: float = 10.0) -> Trajectory:
    """A circle on the board (pen down, 2 mm preload), ``n`` steps of 0.01 s."""
    t = np.arange(n) * 0.01
    w = 2 * np.pi / period_s
    x = np.zeros((n, 13))
    x[:, 0], x[:, 1], x[:, 2], x[:, 3] = r * np.cos(w * t), r * np.sin(w * t), -0.002, 1.0
    x[:, 7], x[:, 8] = -r * w * np.sin(w * t), r * w * np.cos(w * t)
    acc = np.column_stack([-r * w * w * np.cos(w * t), -r * w * w * np.sin(w * t), 0 * t])
    return Trajectory(t, x, acc, np.zeros((n, 4)))


def sequence_speed(cfg: Config, n: int = 1500) -> tuple[float, float]:
    """(flight s, wall s) of the paper's sequence over a 15 s circle, with log, ink and metrics."""
    with tempfile.TemporaryDirectory() as tmp:
        fly_paper(cfg, circle_trajectory(10), tmp)  # warm-up
        t0 = time.perf_counter()
        res = fly_paper(cfg, circle_trajectory(n), tmp)
        wall = time.perf_counter() - t0
    return float(res.metrics["flight_s"]), wall  # type: ignore[arg-type]


def memory_over(cfg: Config, minutes: float = 10.0) -> tuple[float, float, float, str]:
    """(RSS before MB, RSS after MB, wall s, status) over ``minutes`` of simulated hovering."""
    cf = VirtualCrazyflie(cfg)
    cf.hl_takeoff(0.3, 2.0)
    cf.advance(5.0)
    before = rss_mb()
    t0 = time.perf_counter()
    for _ in range(int(minutes * 6000)):
        cf.setpoint_position(0.0, 0.0, 0.3, 0.0)
        cf.advance(0.01)
    return before, rss_mb(), time.perf_counter() - t0, cf.status


def report(cfg: Config, say: Callable[[str], None] = print, minutes: float = 10.0) -> None:
    """Print every measurement."""
    say("15 s flight, 1 kHz physics, 500 Hz attitude, 100 Hz position loop:")
    for ctrl in ("pid", "mellinger"):
        say(f"  vehicle loop, {ctrl:9s}: {vehicle_loop_speed(cfg, ctrl):6.1f}x real time")
    flight, wall = sequence_speed(cfg)
    say(f"  paper sequence with log/ink/metrics: {flight:.1f} s flight in {wall:.2f} s = "
        f"{flight / wall:.1f}x real time")  # fmt: skip
    if minutes > 0:
        b, a, w, st = memory_over(cfg, minutes)
        say(f"{minutes:g} simulated minutes in {w:.1f} s: RSS {b:.1f} MB -> {a:.1f} MB "
            f"({a - b:+.1f} MB), status {st}")  # fmt: skip
