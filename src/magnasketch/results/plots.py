"""The paper's simulation figures for an optimised trajectory, from plain arrays or our objects.

Every function returns a :class:`matplotlib.figure.Figure` (Agg, no pyplot); turn it into PNG bytes
with :func:`magnasketch.results.plotting.fig_to_png`. Times in s, board frame, SI units; angles are
shown in degrees, positions in the xy path in cm. Flight-result figures live in
:mod:`magnasketch.results.flight_plots` and are re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from magnasketch.model.attitude import euler_deg, normalized
from magnasketch.reference import Reference
from magnasketch.results.flight_plots import (  # noqa: F401  (re-exported)
    flight_figures,
    plot_error_histograms,
    plot_ink_over_strokes,
    plot_ink_side_by_side,
    plot_metrics_table,
    plot_z_and_force,
)
from magnasketch.results.plotting import AXIS_COLORS, REF_STYLE, interp_rows, new_figure
from magnasketch.trajectory import Trajectory


def plot_history(
    t: np.ndarray,
    values: np.ndarray,
    *,
    ref_t: np.ndarray | None = None,
    ref_values: np.ndarray | None = None,
    labels: Sequence[str] = ("x", "y", "z"),
    unit: str = "m",
    title: str = "",
) -> Figure:
    """One subplot per column of ``values`` (N, k) over ``t``, the reference dashed."""
    values = np.atleast_2d(np.asarray(values, float).T).T
    k = values.shape[1]
    fig, axes = new_figure(k, 1, size=(8.0, 1.6 + 1.5 * k), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, values[:, j], color=AXIS_COLORS[j % 4], label="trajectory")
        if ref_t is not None and ref_values is not None:
            ax.plot(ref_t, np.asarray(ref_values)[:, j], label="reference", **REF_STYLE)
        ax.set_ylabel(f"{labels[j]} ({unit})")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return fig


def plot_xy_path(
    paths: Mapping[str, np.ndarray],
    *,
    strokes: Sequence[np.ndarray] = (),
    board_size_m: tuple[float, float] | None = None,
    title: str = "Path on the board",
) -> Figure:
    """xy paths (each (N, >=2) m) over the intended strokes, in cm, equal axes."""
    fig, (ax,) = new_figure(size=(7.0, 5.6))
    if board_size_m is not None:
        w, h = board_size_m
        ax.add_patch(
            Rectangle((-50 * w, -50 * h), 100 * w, 100 * h, fill=False, edgecolor="0.6", lw=1)
        )
    for i, s in enumerate(strokes):
        s = np.asarray(s)
        ax.plot(100 * s[:, 0], 100 * s[:, 1], color="#f4a261", linewidth=4, alpha=0.6,
                solid_capstyle="round", label="strokes" if i == 0 else None)  # fmt: skip
    for j, (name, p) in enumerate(paths.items()):
        p = np.asarray(p)
        ax.plot(100 * p[:, 0], 100 * p[:, 1], color=AXIS_COLORS[(j + 2) % 4], linewidth=1,
                label=name)  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    return fig


def plot_tracking_error(
    t: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    ref_t: np.ndarray,
    ref_pos: np.ndarray,
    ref_vel: np.ndarray,
    *,
    title: str = "Tracking error",
) -> Figure:
    """Position error (mm, per axis and norm) and velocity error (mm/s) against the reference,
    which is interpolated onto ``t``."""
    ep = 1000 * (np.asarray(pos) - interp_rows(t, ref_t, ref_pos))
    ev = 1000 * (np.asarray(vel) - interp_rows(t, ref_t, ref_vel))
    fig, axes = new_figure(2, 1, size=(8.0, 5.5), sharex=True)
    for ax, e, unit, name in ((axes[0], ep, "mm", "position"), (axes[1], ev, "mm/s", "velocity")):
        for j, lab in enumerate("xyz"):
            ax.plot(t, e[:, j], color=AXIS_COLORS[j], linewidth=0.9, label=lab)
        ax.plot(t, np.linalg.norm(e, axis=1), color="k", linewidth=1.2, label="|e|")
        ax.set_ylabel(f"{name} error ({unit})")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=4)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def plot_control_effort(
    t: np.ndarray,
    u: np.ndarray,
    *,
    hover_u: float | None = None,
    bounds: tuple[float, float] | None = None,
    title: str = "Control effort",
) -> Figure:
    """Motor commands u1..u4 (model units) with the hover value and the input bounds."""
    fig, (ax,) = new_figure(size=(8.0, 3.8))
    for j in range(u.shape[1]):
        ax.plot(t, u[:, j], color=AXIS_COLORS[j % 4], linewidth=0.9, label=f"u{j + 1}")
    if hover_u is not None:
        ax.axhline(hover_u, label="hover", **REF_STYLE)
    if bounds is not None:
        for b in bounds:
            ax.axhline(b, color="r", linewidth=1, alpha=0.6)
        ax.axhspan(bounds[0], bounds[1], color="g", alpha=0.05, label="bounds")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("motor command")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    ax.set_title(title)
    return fig


def _ref_on(ref: Reference | None, what: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    if ref is None:
        return None, None
    if what == "pos":
        return ref.t, ref.pos
    if what == "vel":
        return ref.t, ref.vel
    if what == "euler":
        e = (
            ref.euler
            if ref.euler is not None
            else np.column_stack([np.zeros(len(ref)), np.zeros(len(ref)), ref.yaw])
        )
        return ref.t, np.degrees(e)
    if what == "rates" and ref.rates is not None:
        return ref.t, np.degrees(ref.rates)
    return None, None


def trajectory_figures(
    traj: Trajectory,
    ref: Reference | None = None,
    *,
    strokes: Sequence[np.ndarray] = (),
    board_size_m: tuple[float, float] | None = None,
    hover_u: float | None = None,
    bounds: tuple[float, float] | None = None,
) -> dict[str, Figure]:
    """The paper's simulation figures for ``traj``, keyed by a short name (title-cased in reports)."""
    t = traj.t
    figs: dict[str, Figure] = {}
    rt, rv = _ref_on(ref, "pos")
    figs["position"] = plot_history(t, traj.pos, ref_t=rt, ref_values=rv, title="Position")
    rt, rv = _ref_on(ref, "euler")
    figs["orientation"] = plot_history(
        t, euler_deg(normalized(traj.quat)), ref_t=rt, ref_values=rv,
        labels=("roll", "pitch", "yaw"), unit="deg", title="Orientation (ZYX Euler angles)",
    )  # fmt: skip
    rt, rv = _ref_on(ref, "vel")
    figs["velocity"] = plot_history(
        t, traj.vel, ref_t=rt, ref_values=rv, labels=("vx", "vy", "vz"), unit="m/s",
        title="Velocity (world frame)",
    )  # fmt: skip
    rt, rv = _ref_on(ref, "rates")
    figs["body rates"] = plot_history(
        t, np.degrees(traj.rates), ref_t=rt, ref_values=rv, labels=("p", "q", "r"),
        unit="deg/s", title="Body rates",
    )  # fmt: skip
    paths = {"trajectory": traj.pos}
    if ref is not None:
        paths = {"reference": ref.pos, **paths}
    figs["xy path"] = plot_xy_path(paths, strokes=strokes, board_size_m=board_size_m)
    if ref is not None:
        figs["tracking error"] = plot_tracking_error(t, traj.pos, traj.vel, ref.t, ref.pos, ref.vel)
    figs["control effort"] = plot_control_effort(t, traj.u, hover_u=hover_u, bounds=bounds)
    return figs
