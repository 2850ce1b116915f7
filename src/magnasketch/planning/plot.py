"""Speed-profile plot of a reference: speed over time with pen state, and the path by speed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from magnasketch.fileio import atomic_path
from magnasketch.reference import Reference


def plot_speed(
    ref: Reference,
    path: str | Path,
    speed_limit_mps: float | None = None,
    accel_limit_mps2: float | None = None,
    title: str = "",
) -> None:
    """Write a PNG: speed and acceleration vs time (pen-down shaded) and the xy path coloured by speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    speed = np.linalg.norm(ref.vel, axis=1)
    acc = np.linalg.norm(ref.acc, axis=1)
    down = ref.pen > 0.5
    fig, (ax_v, ax_xy) = plt.subplots(2, 1, figsize=(10, 9), height_ratios=[1, 1.4])
    ax_v.fill_between(
        ref.t, 0, 1, where=down, color="0.9", transform=ax_v.get_xaxis_transform(), label="pen down"
    )
    ax_v.plot(ref.t, speed, color="C0", lw=1.2, label="speed")
    if speed_limit_mps:
        ax_v.axhline(speed_limit_mps, color="C0", ls="--", lw=0.8, label="drawing speed limit")
    ax_v.set_xlabel("time (s)")
    ax_v.set_ylabel("speed (m/s)", color="C0")
    ax_a = ax_v.twinx()
    ax_a.plot(ref.t, acc, color="C3", lw=0.6, alpha=0.7, label="|acceleration|")
    if accel_limit_mps2:
        ax_a.axhline(accel_limit_mps2, color="C3", ls="--", lw=0.8)
    ax_a.set_ylabel("acceleration (m/s²)", color="C3")
    ax_v.legend(loc="upper left", fontsize=8)
    ax_v.set_title(title or "speed profile")
    xy = ref.pos[:, :2]
    seg = np.stack([xy[:-1], xy[1:]], axis=1)
    lc = LineCollection(
        seg[down[:-1] & down[1:]], array=speed[:-1][down[:-1] & down[1:]], cmap="viridis", lw=1.5
    )
    ax_xy.add_collection(lc)
    up = ~(down[:-1] & down[1:])
    ax_xy.plot(*xy[:-1][up].T, ",", color="0.6")
    ax_xy.autoscale()
    ax_xy.set_aspect("equal")
    ax_xy.set_xlabel("x (m)")
    ax_xy.set_ylabel("y (m)")
    fig.colorbar(lc, ax=ax_xy, label="pen-down speed (m/s)", orientation="horizontal", shrink=0.6)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
