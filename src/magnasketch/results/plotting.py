"""Matplotlib helpers shared by the plot modules: figures without pyplot (Agg, no global state)."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

REF_STYLE = {"color": "0.35", "linestyle": "--", "linewidth": 1.2}
AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4", "#9467bd")


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 5.0), **kw: object):
    """(Figure, axes array) on the Agg canvas; axes always a flat array."""
    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes.ravel()


def fig_to_png(fig: Figure, dpi: int = 110) -> bytes:
    """PNG bytes of ``fig``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def interp_rows(t_new: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of each column of ``values`` (N, k) sampled at ``t`` onto ``t_new``."""
    values = np.asarray(values, float)
    if values.ndim == 1:
        return np.interp(t_new, t, values)
    return np.column_stack([np.interp(t_new, t, values[:, j]) for j in range(values.shape[1])])

