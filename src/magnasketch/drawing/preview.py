"""Preview PNG of a Drawing: board outline, strokes in ink colour, dashed pen-up moves,
numbered stroke starts and the start point. Axes in board millimetres (centre origin, y up)."""

from __future__ import annotations

import os

import numpy as np

from magnasketch.drawing.model import Drawing
from magnasketch.fileio import atomic_write_bytes

INK = "#1f2a44"
PEN_UP = "#d9534f"
MAX_LABELS = 300


def write_preview_png(
    drawing: Drawing,
    path: str | os.PathLike[str],
    start_m: tuple[float, float] | None = None,
    title: str | None = None,
    dpi: int = 110,
) -> None:
    """Render ``drawing`` to a PNG at ``path`` (atomically); ``start_m`` marks the start point."""
    atomic_write_bytes(path, preview_png_bytes(drawing, start_m, title, dpi))


def preview_png_bytes(
    drawing: Drawing,
    start_m: tuple[float, float] | None = None,
    title: str | None = None,
    dpi: int = 110,
) -> bytes:
    """The preview PNG as bytes (see :func:`write_preview_png`)."""
    import io

    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    W, H = (v * 1000.0 for v in drawing.board_size_m)
    fig = Figure(figsize=(8.0, 8.0 * H / W + 0.6))
    ax = fig.add_subplot(1, 1, 1)
    ax.add_patch(Rectangle((-W / 2, -H / 2), W, H, fill=False, ec="#888888", lw=1.2))
    strokes = [s * 1000.0 for s in drawing.strokes]
    ax.add_collection(LineCollection(strokes, colors=INK, linewidths=1.4, capstyle="round"))
    dots = np.array([s[0] for s in strokes if len(s) and np.ptp(s, axis=0).max() < 1e-6])
    if len(dots):
        ax.plot(dots[:, 0], dots[:, 1], "o", color=INK, ms=3)
    moves = []
    if start_m is not None and strokes:
        moves.append([np.asarray(start_m) * 1000.0, strokes[0][0]])
        ax.plot(*moves[0][0], marker="^", color=PEN_UP, ms=8, label="start")
    moves += [[a[-1], b[0]] for a, b in zip(strokes, strokes[1:], strict=False)]
    if moves:
        ax.add_collection(
            LineCollection(moves, colors=PEN_UP, linewidths=0.8, linestyles=(0, (3, 3)))
        )
    if strokes:
        starts = np.array([s[0] for s in strokes])
        ax.plot(starts[:, 0], starts[:, 1], ".", color=PEN_UP, ms=4)
        for i, p in enumerate(starts[:MAX_LABELS]):
            ax.annotate(str(i + 1), p, xytext=(2, 2), textcoords="offset points", fontsize=6)
    ax.set_xlim(-W / 2 - 5, W / 2 + 5)
    ax.set_ylim(-H / 2 - 5, H / 2 + 5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, board centre origin)")
    ax.set_ylabel("y (mm)")
    ax.set_title(
        title
        or (
            f"{len(strokes)} strokes, pen down {drawing.pen_down_m:.3f} m, "
            f"pen up {drawing.pen_up_m:.3f} m, {drawing.lifts} lifts"
        ),
        fontsize=9,
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
