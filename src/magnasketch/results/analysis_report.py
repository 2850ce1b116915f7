"""An HTML page for ``magnasketch analyze --report``: the error table and, per flight, its path
(estimate against the commanded path), the errors over time and their histograms."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from magnasketch.fileio import atomic_write_text
from magnasketch.results.analyze import Analysis, format_table
from magnasketch.results.plotting import new_figure
from magnasketch.results.report import _PAGE, _figures, _section
from magnasketch.results.settings import DEFAULT_RESULTS, ResultsConfig
from magnasketch.results.tracking import TrackedPath, spatial_errors_m, temporal_errors_m


def plot_errors_over_time(tp: TrackedPath, percentile: float = 95.0):  # -> Figure
    """Temporal error per axis and spatial error (mm) against time (or row when untimed)."""
    x = tp.t if tp.t is not None else np.arange(len(tp))
    e = 1000 * temporal_errors_m(tp)
    d = 1000 * spatial_errors_m(tp)
    fig, axes = new_figure(2, 1, size=(8.0, 4.8), sharex=True)
    for j, lab in enumerate("xyz"):
        axes[0].plot(x, e[:, j], lw=0.9, label=lab)
    axes[0].set_ylabel("estimate - commanded (mm)")
    axes[0].legend(fontsize=8, ncol=3, loc="upper right")
    axes[1].plot(x, d, color="k", lw=0.9)
    axes[1].axhline(np.percentile(d, percentile), color="r", lw=1, label=f"p{percentile:g}")
    axes[1].set_ylabel("distance to path (mm)")
    axes[1].legend(fontsize=8, loc="upper right")
    axes[1].set_xlabel("time (s)" if tp.t is not None else "row")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{tp.name}: temporal error is mostly lag; spatial error is the drawing error")
    return fig


def write_analysis_report(
    out_dir: str | Path,
    analysis: Analysis,
    *,
    title: str = "Magnasketch flight analysis",
    cfg: ResultsConfig = DEFAULT_RESULTS,
) -> Path:
    """Write ``out_dir/report.html`` for an :class:`Analysis`; returns its path."""
    from datetime import UTC, datetime

    from magnasketch.results.flight_plots import plot_error_histograms
    from magnasketch.results.plots import plot_xy_path

    out = Path(out_dir)
    sections = [("table", "Error table", f"<pre>{html.escape(format_table(analysis))}</pre>")]
    for i, (fm, tp) in enumerate(zip(analysis.files, analysis.tracks, strict=True)):
        figs = {
            "path": plot_xy_path(
                {"commanded": tp.ref, "estimate": tp.est}, title=f"{fm.name}: path"
            ),
            "over time": plot_errors_over_time(tp, analysis.percentile),
            "histograms": plot_error_histograms(
                temporal_errors_m(tp),
                spatial_errors_m(tp),
                bins=cfg.histogram_bins,
                percentile=analysis.percentile,
                title=fm.name,
            ),  # fmt: skip
        }
        sections.append((f"f{i}", fm.name, _figures(figs, cfg)))
    nav = " ".join(f'<a href="#{sid}">{html.escape(t)}</a>' for sid, t, _ in sections)
    page = _PAGE.format(
        title=html.escape(title),
        stamp=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        nav=nav,
        summary='<p class="verdict">The body against its setpoints: how far each flight\'s '
        "position estimate was from the commanded position (per axis in cm, as in the paper's "
        "table; spatial in mm). Not the ink on the board: see each run's report.html.</p>",
        body="\n".join(_section(*s) for s in sections),
    )
    path = out / "report.html"
    atomic_write_text(path, page)
    return path
