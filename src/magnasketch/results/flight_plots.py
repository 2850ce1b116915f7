"""Flight-result figures: ink over the intended strokes, error histograms, z and contact force over
time, and a metrics table. Inputs are plain arrays or a :class:`~magnasketch.flightlog.FlightLog`.
Board frame; positions shown in cm or mm, forces in mN.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from magnasketch.flightlog import MODES, FlightLog
from magnasketch.results.plotting import AXIS_COLORS, REF_STYLE, new_figure

DRAW_MODE = MODES.index("draw")


def plot_ink_over_strokes(
    ink_png: str | Path | bytes,
    extent_m: tuple[float, float, float, float],
    strokes: Sequence[np.ndarray] = (),
    *,
    title: str = "Ink on the board (strokes in colour)",
) -> Figure:
    """The ink image covering ``extent_m`` = (xmin, xmax, ymin, ymax) m, row 0 at the top, with
    the intended strokes drawn over it thinly."""
    from PIL import Image

    from magnasketch.errors import UserError

    if not isinstance(ink_png, bytes) and not Path(ink_png).is_file():
        raise UserError(f"ink image {ink_png} not found: check the path")
    src = io.BytesIO(ink_png) if isinstance(ink_png, bytes) else ink_png
    with Image.open(src) as im:
        img = np.asarray(im.convert("RGB"))
    xmin, xmax, ymin, ymax = (100 * v for v in extent_m)
    fig, (ax,) = new_figure(size=(7.0, 7.0 * (ymax - ymin) / max(xmax - xmin, 1e-9) + 0.6))
    ax.imshow(img, extent=(xmin, xmax, ymin, ymax), origin="upper", interpolation="antialiased")
    for i, s in enumerate(strokes):
        s = np.asarray(s)
        ax.plot(100 * s[:, 0], 100 * s[:, 1], color="#e76f51", linewidth=0.8, alpha=0.8,
                label="intended strokes" if i == 0 else None)  # fmt: skip
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")
    if strokes:
        ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    return fig


def plot_ink_side_by_side(
    inks: Mapping[str, tuple[str | Path | bytes, tuple[float, float, float, float]]],
    strokes: Sequence[np.ndarray] = (),
    *,
    cols: int = 4,
    title: str = "Ink of each method",
) -> Figure:
    """One panel per entry ``name -> (ink PNG, extent_m)``, same axes limits, strokes overlaid."""
    from PIL import Image

    from magnasketch.errors import UserError

    if not inks:
        raise UserError("no ink images to show")
    n = len(inks)
    cols = min(cols, n)
    rows = -(-n // cols)
    ext = np.array([e for _, e in inks.values()], float)
    lim = (
        100 * ext[:, 0].min(),
        100 * ext[:, 1].max(),
        100 * ext[:, 2].min(),
        100 * ext[:, 3].max(),
    )
    w = 3.6 * (lim[1] - lim[0]) / max(lim[3] - lim[2], 1e-9)
    fig, axes = new_figure(rows, cols, size=(w * cols, 3.6 * rows + 0.5))
    for ax, (name, (png, e)) in zip(axes, inks.items(), strict=False):
        if not isinstance(png, bytes) and not Path(png).is_file():
            raise UserError(f"ink image {png} not found: check the path")
        with Image.open(io.BytesIO(png) if isinstance(png, bytes) else png) as im:
            ax.imshow(np.asarray(im.convert("RGB")), extent=[100 * v for v in e], origin="upper")
        for s in strokes:
            s = np.asarray(s)
            ax.plot(100 * s[:, 0], 100 * s[:, 1], color="#e76f51", lw=0.6, alpha=0.7)
        ax.set_xlim(lim[0], lim[1])
        ax.set_ylim(lim[2], lim[3])
        ax.set_title(name, fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in axes[n:]:
        ax.axis("off")
    fig.suptitle(title)
    return fig


def plot_error_histograms(
    temporal_m: np.ndarray,
    spatial_m: np.ndarray | None = None,
    *,
    bins: int = 40,
    percentile: float = 95.0,
    title: str = "Tracking error distribution",
) -> Figure:
    """Histograms of the temporal error per axis (mm) and of the spatial xy error (mm)."""
    e = 1000 * np.asarray(temporal_m, float)
    k = 2 if spatial_m is not None else 1
    fig, axes = new_figure(1, k, size=(4.2 * k + 1.0, 3.8))
    lim = float(np.percentile(np.abs(e), 99.5)) if e.size else 1.0
    edges = np.linspace(-lim, lim, bins + 1)
    for j, lab in enumerate("xyz"):
        axes[0].hist(e[:, j], bins=edges, histtype="step", color=AXIS_COLORS[j], lw=1.4,
                     label=f"{lab}: mean |e| {np.abs(e[:, j]).mean():.1f} mm")  # fmt: skip
    axes[0].set_xlabel("estimate - commanded (mm)")
    axes[0].set_ylabel("samples")
    axes[0].legend(fontsize=8)
    axes[0].set_title("temporal (same instant)")
    if spatial_m is not None:
        d = 1000 * np.asarray(spatial_m, float)
        axes[1].hist(d, bins=bins, color="#457b9d", alpha=0.8)
        p = float(np.percentile(d, percentile))
        axes[1].axvline(d.mean(), color="k", lw=1.2, label=f"mean {d.mean():.1f} mm")
        axes[1].axvline(p, color="r", lw=1.2, label=f"p{percentile:g} {p:.1f} mm")
        axes[1].set_xlabel("distance to the commanded path (mm)")
        axes[1].legend(fontsize=8)
        axes[1].set_title("spatial (xy, nearest point)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def plot_z_and_force(
    t: np.ndarray,
    z_m: Mapping[str, np.ndarray],
    force_N: np.ndarray | None = None,
    *,
    draw: np.ndarray | None = None,
    title: str = "Height and contact force",
) -> Figure:
    """z curves (mm; 0 = stylus on the board) and the board normal force (mN); the drawing phase
    (``draw`` mask) is shaded."""
    has_f = force_N is not None and np.isfinite(force_N).any()
    fig, axes = new_figure(2 if has_f else 1, 1, size=(8.0, 5.2 if has_f else 3.2), sharex=True)
    for j, (name, z) in enumerate(z_m.items()):
        style = REF_STYLE if name.startswith("sp") else {"color": AXIS_COLORS[j % 4], "lw": 1.0}
        axes[0].plot(t, 1000 * np.asarray(z), label=name, **style)
    axes[0].axhline(0.0, color="k", lw=0.6)
    axes[0].set_ylabel("z (mm)")
    axes[0].legend(loc="upper right", fontsize=8)
    if has_f:
        axes[1].plot(t, 1000 * np.asarray(force_N), color="#6a4c93", lw=1.0)
        axes[1].set_ylabel("normal force (mN)")
    if draw is not None and np.any(draw):
        d = np.asarray(draw, bool).astype(int)
        starts = np.flatnonzero(np.diff(np.r_[0, d]) == 1)
        ends = np.flatnonzero(np.diff(np.r_[d, 0]) == -1)
        for ax in axes:
            for a, b in zip(starts, ends, strict=True):
                ax.axvspan(t[a], t[b], color="#2a9d8f", alpha=0.08, lw=0)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def plot_metrics_table(metrics: Mapping[str, object], *, title: str = "Metrics") -> Figure:
    """A two-column table of ``metrics`` as a figure (the report also has it as HTML)."""
    rows = [[k, _fmt(v)] for k, v in metrics.items()]
    fig, (ax,) = new_figure(size=(6.0, 0.6 + 0.3 * max(len(rows), 1)))
    ax.axis("off")
    if rows:
        tab = ax.table(cellText=rows, colLabels=["metric", "value"], loc="center", cellLoc="left")
        tab.auto_set_font_size(False)
        tab.set_fontsize(9)
    ax.set_title(title)
    return fig


def flight_figures(
    log: FlightLog,
    *,
    strokes: Sequence[np.ndarray] = (),
    ink_png: str | Path | bytes | None = None,
    ink_extent_m: tuple[float, float, float, float] | None = None,
    bins: int = 40,
    percentile: float = 95.0,
) -> dict[str, Figure]:
    """Flight figures for one of our logs (ink only when an ink image and its extent are given)."""
    from magnasketch.results.tracking import spatial_errors_m, temporal_errors_m, tracked_from_log

    figs: dict[str, Figure] = {}
    if ink_png is not None and ink_extent_m is not None:
        figs["ink"] = plot_ink_over_strokes(ink_png, ink_extent_m, strokes)
    tp = tracked_from_log(log)
    figs["error histograms"] = plot_error_histograms(
        temporal_errors_m(tp), spatial_errors_m(tp), bins=bins, percentile=percentile
    )
    t = log.col("t")
    zs = {"sp_z": log.col("sp_z"), "est_z": log.col("est_z")}
    for name in ("true_z", "tip_z"):
        if np.isfinite(log.col(name)).any():
            zs[name] = log.col(name)
    figs["z and force"] = plot_z_and_force(
        t, zs, log.col("normal_force_N"), draw=log.col("mode") == DRAW_MODE
    )
    return figs
