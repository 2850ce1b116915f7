"""report.html: one self-contained page (figures as base64 PNG, the 3D replay embedded) showing
whatever is given: drawing, reference, optimised trajectory, flight log, metrics, ink image.

The replay is embedded in an ``<iframe srcdoc>`` and also written beside the report as
``replay.html`` for a full-window view. Everything is written atomically; nothing needs a network.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.config.model import ModelParams
from magnasketch.drawing.model import Drawing
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text
from magnasketch.flightlog import MODES, FlightLog
from magnasketch.reference import Reference
from magnasketch.results.settings import DEFAULT_RESULTS, ResultsConfig
from magnasketch.trajectory import Trajectory

REPORT_NAME = "report.html"
REPLAY_NAME = "replay.html"


def _img(fig: Any, cfg: ResultsConfig, alt: str) -> str:
    from magnasketch.results.plotting import fig_to_png

    data = base64.b64encode(fig_to_png(fig, dpi=cfg.figure_dpi)).decode("ascii")
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}"></figure>'


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return f"{float(v):.4g}"
    if isinstance(v, list | tuple):
        return ", ".join(_fmt(x) for x in v)
    return str(v)


def metrics_table_html(metrics: Mapping[str, Any]) -> str:
    """A two-column HTML table of (flattened) ``metrics``."""
    rows = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{html.escape(_fmt(v))}</td></tr>"
        for k, v in _flatten(metrics).items()
    )
    return f'<table class="metrics"><tr><th>metric</th><th>value</th></tr>{rows}</table>'


def log_metrics(log: FlightLog, cfg: ResultsConfig = DEFAULT_RESULTS) -> dict[str, float]:
    """The paper's temporal errors (cm) and our spatial errors (mm) of a log's drawing phase."""
    from magnasketch.results.analyze import file_metrics
    from magnasketch.results.tracking import tracked_from_log

    tp = tracked_from_log(log)
    m = file_metrics(tp, cfg)
    t = log.col("t")
    draw = log.col("mode") == MODES.index("draw")
    return {
        "flight duration (s)": float(t[-1] - t[0]),
        "drawing time (s)": float(draw.sum() * np.median(np.diff(t))) if len(t) > 1 else 0.0,
        "mean |x error| (cm)": 100 * m.mean_abs_x_m,
        "mean |y error| (cm)": 100 * m.mean_abs_y_m,
        "mean |z error| (cm)": 100 * m.mean_abs_z_m,
        "spatial error mean (mm)": 1000 * m.spatial_mean_m,
        f"spatial error p{cfg.spatial_percentile:g} (mm)": 1000 * m.spatial_p_m,
        "spatial error max (mm)": 1000 * m.spatial_max_m,
    }


def _section(sid: str, title: str, body: str) -> str:
    return f'<section id="{sid}"><h2>{html.escape(title)}</h2>{body}</section>'


def _figures(figs: Mapping[str, Any], cfg: ResultsConfig) -> str:
    return '<div class="grid">' + "".join(_img(f, cfg, k) for k, f in figs.items()) + "</div>"


def write_report(
    out_dir: str | Path,
    *,
    drawing: Drawing | None = None,
    reference: Reference | None = None,
    trajectory: Trajectory | None = None,
    log: FlightLog | None = None,
    metrics: dict | None = None,
    ink_png: str | Path | None = None,
    ink_extent_m: tuple[float, float, float, float] | None = None,
    hover_u: float | None = None,
    u_bounds: tuple[float, float] | None = None,
    model: ModelParams | None = None,
    title: str = "Magnasketch report",
    cfg: ResultsConfig = DEFAULT_RESULTS,
) -> Path:
    """Write ``out_dir/report.html`` (and ``replay.html`` when a log is given); returns its path.

    ``ink_extent_m`` = (xmin, xmax, ymin, ymax) of ``ink_png`` in the board frame (m); by default the
    image is taken from ``metrics["ink_extent_m"]`` if there, else to cover the whole board (the drawing's ``board_size_m``, else 0.40 x 0.30 m)
    centred on the origin. ``hover_u``/``u_bounds`` mark the control-effort plot; given ``model``
    instead, they are its free-air hover command and its ``u_min``/``u_max``.
    """
    from magnasketch.results import flight_plots as fp
    from magnasketch.results import plots

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    board = drawing.board_size_m if drawing is not None else (0.40, 0.30)
    strokes: Sequence[np.ndarray] = drawing.strokes if drawing is not None else ()
    sections: list[tuple[str, str, str]] = []

    all_metrics: dict[str, Any] = {}
    notes: list[str] = []
    if log is not None:
        try:
            all_metrics.update(log_metrics(log, cfg))
        except UserError as e:
            notes.append(f"The flight log cannot be scored: {e}")
    if metrics:
        all_metrics.update(metrics)
    if all_metrics:
        sections.append(("metrics", "Metrics", metrics_table_html(all_metrics)))

    flight: dict[str, Any] = {}
    if ink_png is not None:
        w, h = board
        given = ink_extent_m or (metrics or {}).get("ink_extent_m")
        extent = tuple(given) if given is not None else (-w / 2, w / 2, -h / 2, h / 2)
        flight["ink"] = fp.plot_ink_over_strokes(ink_png, extent, strokes)
    if log is not None:
        try:
            flight.update(
                fp.flight_figures(log, bins=cfg.histogram_bins, percentile=cfg.spatial_percentile)
            )
        except UserError:
            pass  # already noted with the metrics
        flight["xy flown"] = plots.plot_xy_path(
            {"commanded": log.cols("sp_x", "sp_y"), "estimate": log.cols("est_x", "est_y")},
            strokes=strokes,
            board_size_m=board,
            title="Flown path on the board",
        )
    if flight:
        sections.append(("flight", "Flight results", _figures(flight, cfg)))

    replay_page = None
    if log is not None:
        from magnasketch.results.replay import replay_from_log

        try:
            replay_page = replay_from_log(
                log, strokes=strokes, board_size_m=board, cfg=cfg, title=title
            )
        except ValueError as e:
            notes.append(f"No 3D replay: {e}")
    if replay_page is not None:
        page = replay_page
        body = (
            f'<p><a href="{REPLAY_NAME}">Open the replay full window</a>. Drag to orbit, scroll '
            "to zoom; <em>Open Controls</em> &rarr; Animations to play, pause or scrub.</p>"
            f'<iframe id="replay-frame" title="3D replay" srcdoc="{html.escape(page, quote=True)}">'
            "</iframe>"
        )
        sections.append(("replay", "3D replay", body))

    if trajectory is not None:
        if model is not None:
            from magnasketch.model.equilibrium import hover

            hover_u = float(hover(model, z=0.3)[1][0]) if hover_u is None else hover_u
            u_bounds = (model.u_min, model.u_max) if u_bounds is None else u_bounds
        figs = plots.trajectory_figures(
            trajectory, reference, strokes=strokes, board_size_m=board, hover_u=hover_u,
            bounds=u_bounds,
        )  # fmt: skip
        sections.append(("trajectory", "Optimised trajectory", _figures(figs, cfg)))
    elif reference is not None:
        figs = {
            "position": plots.plot_history(reference.t, reference.pos, title="Reference position"),
            "velocity": plots.plot_history(
                reference.t,
                reference.vel,
                labels=("vx", "vy", "vz"),
                unit="m/s",
                title="Reference velocity",
            ),  # fmt: skip
        }
        sections.append(("reference", "Reference", _figures(figs, cfg)))

    if drawing is not None:
        stats = {
            "strokes": len(drawing.strokes),
            "pen-down length (m)": drawing.pen_down_m,
            "pen-up travel (m)": drawing.pen_up_m,
            "board (m)": list(drawing.board_size_m),
        }
        fig = plots.plot_xy_path({}, strokes=strokes, board_size_m=board, title="Drawing")
        sections.append(
            ("drawing", "Drawing", metrics_table_html(stats) + _figures({"d": fig}, cfg))
        )

    if notes:
        body = "".join(f'<p class="note">{html.escape(n)}</p>' for n in notes)
        sections.insert(0, ("notes", "Notes", body))
    if not sections:
        sections.append(("empty", "Nothing to show", "<p>No inputs were given.</p>"))
    nav = " ".join(f'<a href="#{sid}">{html.escape(t)}</a>' for sid, t, _ in sections)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    page = _PAGE.format(
        title=html.escape(title),
        stamp=stamp,
        nav=nav,
        body="\n".join(_section(*s) for s in sections),
    )
    if replay_page is not None:
        from magnasketch.results.replay import write_replay

        write_replay(out / REPLAY_NAME, replay_page)
    path = out / REPORT_NAME
    atomic_write_text(path, page)
    return path


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><title>{title}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body {{ font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1280px; padding: 0 16px 40px;
  color: #222; background: #fafafa; }}
header {{ border-bottom: 1px solid #ddd; padding: 12px 0; }}
header h1 {{ margin: 0 0 4px; font-size: 24px; }}
nav a {{ margin-right: 14px; color: #1d5fa8; text-decoration: none; }}
section {{ margin-top: 28px; }}
h2 {{ font-size: 19px; border-left: 4px solid #2a9d8f; padding-left: 8px; }}
.grid {{ display: grid; grid-template-columns: repeat(auto-fill, minmax(520px, 1fr)); gap: 12px; }}
figure {{ margin: 0; background: #fff; border: 1px solid #e3e3e3; padding: 6px; }}
figure img {{ width: 100%; height: auto; display: block; }}
table.metrics {{ border-collapse: collapse; background: #fff; }}
table.metrics td, table.metrics th {{ border: 1px solid #ddd; padding: 4px 10px; text-align: left; }}
table.metrics td:last-child {{ text-align: right; font-variant-numeric: tabular-nums; }}
p.note {{ background: #fff4e5; border-left: 4px solid #f4a261; padding: 6px 10px; }}
iframe#replay-frame {{ width: 100%; height: 560px; border: 1px solid #ccc; background: #000; }}
</style></head>
<body>
<header><h1>{title}</h1><div>Generated {stamp} by magnasketch.</div><nav>{nav}</nav></header>
{body}
</body>
</html>
"""
