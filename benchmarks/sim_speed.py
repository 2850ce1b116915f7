"""Simulator speed and memory: a 15 s flight with 1 kHz physics, and a 10-minute flight.

Prints the real-time factor (simulated seconds per wall-clock second) for the bare vehicle loop
(PID and Mellinger) and for the whole paper sequence with logging, and the resident memory before
and after 10 simulated minutes of hovering (it must stay flat).

    .venv/bin/python benchmarks/sim_speed.py
"""

from __future__ import annotations

import resource
import tempfile
import time

import numpy as np

from magnasketch.config import load_config
from magnasketch.sim.sequence import fly_lowlevel
from magnasketch.sim.vehicle import VirtualCrazyflie
from magnasketch.trajectory import Trajectory


def rss_mb() -> float:
    """Current resident set size (MB), from /proc."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * resource.getpagesize() / 1e6


def vehicle_loop(cfg, controller: str, seconds: float) -> float:
    cf = VirtualCrazyflie(cfg, controller=controller)
    cf.advance(0.02)  # compile / load the numba cache outside the timing
    cf.hl_takeoff(0.3, 2.0)
    t0 = time.perf_counter()
    for k in range(int(seconds / 0.01)):
        if k > 300:
            cf.setpoint_position(0.05 * np.sin(k * 0.01), 0.0, 0.3, 0.0)
        cf.advance(0.01)
        cf.estimate()
    return seconds / (time.perf_counter() - t0)


def circle(n: int) -> Trajectory:
    t = np.arange(n) * 0.01
    w = 2 * np.pi / 10
    x = np.zeros((n, 13))
    x[:, 0], x[:, 1], x[:, 3] = 0.1 * np.cos(w * t), 0.1 * np.sin(w * t), 1.0
    x[:, 2] = -0.002
    x[:, 7], x[:, 8] = -0.1 * w * np.sin(w * t), 0.1 * w * np.cos(w * t)
    acc = np.column_stack([-0.1 * w * w * np.cos(w * t), -0.1 * w * w * np.sin(w * t), 0 * t])
    return Trajectory(t, x, acc, np.zeros((n, 4)))


def main() -> None:
    cfg = load_config()
    print("15 s flight, 1 kHz physics, 500 Hz attitude, 100 Hz position loop (2-core machine):")
    for ctrl in ("pid", "mellinger"):
        print(f"  vehicle loop, {ctrl:9s}: {vehicle_loop(cfg, ctrl, 15.0):6.1f}x real time")
    traj = circle(1500)
    with tempfile.TemporaryDirectory() as tmp:
        fly_lowlevel(cfg, circle(10), tmp)  # warm-up
        t0 = time.perf_counter()
        res = fly_lowlevel(cfg, traj, tmp)
        wall = time.perf_counter() - t0
    flight = float(res.metrics["flight_s"])  # type: ignore[arg-type]
    print(f"  paper sequence with log/ink/metrics: {flight:.1f} s flight in {wall:.2f} s = "
          f"{flight / wall:.1f}x real time")  # fmt: skip
    cf = VirtualCrazyflie(cfg)
    cf.hl_takeoff(0.3, 2.0)
    cf.advance(5.0)
    before = rss_mb()
    t0 = time.perf_counter()
    for _ in range(60000):  # 10 minutes at 100 Hz
        cf.setpoint_position(0.0, 0.0, 0.3, 0.0)
        cf.advance(0.01)
    after = rss_mb()
    print(f"10 simulated minutes in {time.perf_counter() - t0:.1f} s: RSS {before:.1f} MB -> "
          f"{after:.1f} MB ({after - before:+.1f} MB), status {cf.status}")  # fmt: skip


if __name__ == "__main__":
    main()
