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


CAPTIONS = {
    "ink": "The ink the stylus left on the board (dark) over the intended strokes (orange): what "
    "the ink-against-strokes figures measure.",
    "error histograms": "How far the drone's position estimate was from its setpoint while "
    "drawing: per axis at each instant, and as the distance to the setpoint path.",
    "z and force": "Height of the setpoint, the estimate and (simulator) the true body and stylus "
    "tip, with the contact force; shaded: the pen-down phase.",
    "xy flown": "The path the drone flew (its position estimate) over the strokes.",
    "xy setpoints": "The setpoints sent to the drone. After learning they lead and overshoot the "
    "strokes on purpose, to cancel the drone's lag; so they need not lie on the strokes.",
    "position": "Position of the optimised trajectory (solid) against the reference (dashed).",
    "orientation": "Roll, pitch and yaw of the optimised trajectory.",
    "velocity": "Velocity of the optimised trajectory against the reference.",
    "body rates": "Angular rates of the optimised trajectory.",
    "xy path": "The optimised trajectory and the reference over the strokes, seen from above.",
    "tracking error": "How far the optimised trajectory is from the reference, in position and "
    "velocity.",
    "control effort": "Motor commands of the optimised trajectory, with the hover command and "
    "the limits.",
    "d": "The strokes to draw, in order, on the board.",
    "path": "The commanded path and the position estimate, seen from above.",
    "over time": "The estimate's error against the command over the flight.",
    "histograms": "How far the estimate was from the command: per axis at each instant, and as "
    "the distance to the commanded path.",
}


def _img(fig: Any, cfg: ResultsConfig, alt: str, caption: str | None = None) -> str:
    from magnasketch.results.plotting import fig_to_png

    data = base64.b64encode(fig_to_png(fig, dpi=cfg.figure_dpi)).decode("ascii")
    cap = caption or CAPTIONS.get(alt) or alt
    return (
        f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(cap)}</figcaption></figure>"
    )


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


def metrics_table_html(metrics: Mapping[str, Any], caption: str | None = None) -> str:
    """A two-column HTML table of (flattened) ``metrics``: label, value."""
    rows = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{html.escape(_fmt(v))}</td></tr>"
        for k, v in _flatten(metrics).items()
    )
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f'<table class="metrics">{cap}<tr><th>what</th><th>value</th></tr>{rows}</table>'


def log_metrics(log: FlightLog, cfg: ResultsConfig = DEFAULT_RESULTS) -> dict[str, float]:
    """The body against its setpoints over a log's drawing phase (m) and its times (s): the
    paper's mean absolute errors per axis, our distance to the setpoint path (mean, the
    configured percentile, max), the log's span ``flight_s`` and its drawing time ``draw_s``."""
    from magnasketch.results.analyze import file_metrics
    from magnasketch.results.tracking import tracked_from_log

    tp = tracked_from_log(log)
    m = file_metrics(tp, cfg)
    t = log.col("t")
    draw = log.col("mode") == MODES.index("draw")
    return {
        "flight_s": float(t[-1] - t[0]),
        "draw_s": float(draw.sum() * np.median(np.diff(t))) if len(t) > 1 else 0.0,
        "mean_abs_x_m": m.mean_abs_x_m,
        "mean_abs_y_m": m.mean_abs_y_m,
        "mean_abs_z_m": m.mean_abs_z_m,
        "spatial_mean_m": m.spatial_mean_m,
        "spatial_p_m": m.spatial_p_m,
        "spatial_max_m": m.spatial_max_m,
    }


def _numbers_html(nums: Any) -> str:
    """The metrics section: one table per kind of figure, ink against strokes first."""
    groups = [
        ("Ink against the strokes (what is on the board)", nums.ink),
        ("Ink after aligning it to the strokes (the placement error removed)", nums.aligned),
        ("Body against its setpoints (position estimate vs commanded, drawing phase)", nums.body),
        ("Flight", nums.flight),
        ("Other values (metrics.json keys)", nums.other),
    ]
    return "".join(
        '<table class="metrics"><caption>' + html.escape(title) + "</caption>"
        + "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in rows)
        + "</table>"
        for title, rows in groups if rows
    )  # fmt: skip


def _section(sid: str, title: str, body: str) -> str:
    return f'<section id="{sid}"><h2>{html.escape(title)}</h2>{body}</section>'


def _figures(figs: Mapping[str, Any], cfg: ResultsConfig) -> str:
    """The figures in a grid, each with its caption (:data:`CAPTIONS`, else its name)."""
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
    drawing_notes: Sequence[str] = (),
    parts_html: str = "",
) -> Path:
    """Write ``out_dir/report.html`` (and ``replay.html`` when a log is given); returns its path.

    ``ink_extent_m`` = (xmin, xmax, ymin, ymax) of ``ink_png`` in the board frame (m); by default the
    image is taken from ``metrics["ink_extent_m"]`` if there, else to cover the whole board (the drawing's ``board_size_m``, else 0.40 x 0.30 m)
    centred on the origin. ``hover_u``/``u_bounds`` mark the control-effort plot; given ``model``
    instead, they are its free-air hover command and its ``u_min``/``u_max``.
    ``drawing_notes``: what the drawing stage could not draw, shown as warnings at the top.
    ``parts_html``: a drawing flown in parts, one battery each: their table, shown after the metrics.

    The page opens with a verdict line (coverage, mean ink distance, time) and warnings (a flight
    that did not end normally, saturated motors, poor coverage, what was not drawn); the metrics
    come as labelled tables, ink against strokes first (see :mod:`report_numbers`).
    """
    from magnasketch.results import flight_plots as fp
    from magnasketch.results import plots
    from magnasketch.results.report_numbers import report_numbers

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    board = drawing.board_size_m if drawing is not None else (0.40, 0.30)
    strokes: Sequence[np.ndarray] = drawing.strokes if drawing is not None else ()
    sections: list[tuple[str, str, str]] = []

    notes: list[str] = []
    from_log: dict[str, float] = {}
    if log is not None:
        try:
            from_log = log_metrics(log, cfg)
        except UserError as e:
            notes.append(f"The flight log cannot be scored: {e}")
    if model is not None and u_bounds is None:
        u_bounds = (model.u_min, model.u_max)
    nums = report_numbers(metrics, from_log, drawing_notes, u_max=u_bounds[1] if u_bounds else 1.0)
    if metrics or from_log:
        sections.append(("metrics", "Metrics", _numbers_html(nums)))
    if parts_html:
        sections.append(("parts", "Parts (one battery each)", parts_html))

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
            {"flown (estimate)": log.cols("est_x", "est_y")},
            strokes=strokes,
            board_size_m=board,
            title="Flown path on the board",
        )
        flight["xy setpoints"] = plots.plot_xy_path(
            {"setpoints sent": log.cols("sp_x", "sp_y")},
            strokes=strokes,
            board_size_m=board,
            title="Setpoints sent (learned)",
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
    summary = (f'<p class="verdict">{html.escape(nums.verdict)}</p>' if nums.verdict else "") + "".join(
        f'<p class="warning">{html.escape(w)}</p>' for w in nums.warnings
    )  # fmt: skip
    page = _PAGE.format(
        title=html.escape(title),
        stamp=stamp,
        nav=nav,
        summary=summary,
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
p.verdict {{ font-size: 18px; font-weight: 600; margin: 10px 0; }}
p.warning {{ background: #fdecea; border-left: 4px solid #d62828; padding: 6px 10px; }}
table.metrics caption {{ text-align: left; font-weight: 600; padding: 10px 0 4px; }}
table.metrics {{ margin-bottom: 8px; min-width: 520px; }}
figcaption {{ font-size: 13px; color: #555; padding: 4px 2px 0; }}
iframe#replay-frame {{ width: 100%; height: 560px; border: 1px solid #ccc; background: #000; }}
</style></head>
<body>
<header><h1>{title}</h1><div>Generated {stamp} by magnasketch.</div>{summary}<nav>{nav}</nav></header>
{body}
</body>
</html>
"""
