"""Ordered strokes to a timed reference with pen lifts.

Sequence (board frame, z = 0 is the stylus touching the board with the drone level): hover
above the first stroke start at ``+lift_height`` for ``hold_s``, lower to ``-preload``, dwell,
draw the stroke, then one pen-up motion (lift, travel at lift height, lower onto the next
start; see :mod:`magnasketch.planning.penup`), dwell, draw, ... lift after the last stroke and
hover there for ``hold_s``. Strokes and pen-up motions start and end at rest and are
acceleration-limited, so velocity never steps. Yaw is 0 throughout."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from magnasketch.config import Config, PlanningConfig
from magnasketch.drawing import Drawing
from magnasketch.filters import moving_average
from magnasketch.planning.checks import check_drawing, planning_settings, profile_name
from magnasketch.planning.paper_timing import finite_difference_stroke, inverse_curvature_stroke
from magnasketch.planning.path import clean_polyline, rounded_path, split_at_cusps
from magnasketch.planning.penup import pen_up_motions
from magnasketch.planning.profile import plan_speed
from magnasketch.planning.segments import (
    DWELL,
    HOLD,
    STROKE,
    Hold,
    Motion,
    Segment,
    sample_chain,
)
from magnasketch.planning.summary import PlanSummary, summarize
from magnasketch.reference import Reference


@dataclass(frozen=True)
class Plan:
    """A planned reference, its summary, the settings used and each segment's time span.

    spans: (kind, t_start_s, t_end_s, stroke index or -1) with kind one of hold, lower, dwell,
    stroke, lift, transit.
    """

    reference: Reference
    summary: PlanSummary
    settings: PlanningConfig
    profile: str
    spans: list[tuple[str, float, float, int]]


def plan(
    drawing: Drawing,
    cfg: Config,
    profile: str | None = None,
    check_board: bool = True,
    **overrides: Any,
) -> Plan:
    """Plan ``drawing`` with ``cfg.planning`` (fields overridable by keyword, e.g. speed_mps=0.08).

    ``profile``: 'trapezoid' (default from config), 'finite-difference' or 'inverse-curvature'.
    Raises UserError for bad settings, an empty drawing or strokes outside the board.
    """
    p = planning_settings(cfg, **overrides)
    name = profile_name(profile or p.profile)
    strokes = check_drawing(drawing, cfg, check_board=check_board)
    segments = _segments(strokes, p, name)
    smp = sample_chain(segments, p.dt_s)
    pos, vel, acc = smp.pos, smp.vel, smp.acc
    taps = int(round(p.smoothing_s / p.dt_s)) // 2 * 2 + 1
    if taps > 1:
        pos, vel, acc = (moving_average(x, taps) for x in (pos, vel, acc))
    n = len(smp.t)
    ref = Reference(t=smp.t, pos=pos, vel=vel, acc=acc, yaw=np.zeros(n), pen=smp.pen.astype(float))
    return Plan(reference=ref, summary=summarize(ref), settings=p, profile=name, spans=smp.spans)


def plan_reference(
    drawing: Drawing, cfg: Config, profile: str | None = None, **overrides: Any
) -> Reference:
    """The timed reference for ``drawing`` (see :func:`plan`; profile None = cfg.planning.profile,
    'trapezoid' unless configured)."""
    return plan(drawing, cfg, profile, **overrides).reference


def _segments(strokes: list[np.ndarray], p: PlanningConfig, profile: str) -> list[Segment]:
    z_down, z_up = -p.preload_m, p.lift_height_m
    segs: list[Segment] = []

    def at(xy: np.ndarray, z: float) -> np.ndarray:
        return np.array([xy[0], xy[1], z])

    first = strokes[0][0]
    segs.append(Hold(HOLD, at(first, z_up), p.hold_s, pen=0))
    for i, stroke in enumerate(strokes):
        prev_end = strokes[i - 1][-1] if i > 0 else None
        segs.extend(pen_up_motions(prev_end, stroke[0], p))
        if p.dwell_s > 0:
            segs.append(Hold(DWELL, at(stroke[0], z_down), p.dwell_s, pen=1, stroke=i))
        pts = np.column_stack([stroke, np.full(len(stroke), z_down)])
        segs.extend(_stroke_segments(pts, p, profile, i))
    segs.extend(pen_up_motions(strokes[-1][-1], None, p))
    segs.append(Hold(HOLD, at(strokes[-1][-1], z_up), p.hold_s, pen=0))
    return [s for s in segs if s.duration > 0 or s is segs[-1]]


def _stroke_segments(pts: np.ndarray, p: PlanningConfig, profile: str, index: int) -> list[Segment]:
    pts = clean_polyline(pts, p.min_segment_m)
    if len(pts) < 2:
        return []
    if profile == "finite-difference":
        return [finite_difference_stroke(pts, p.speed_mps, index)]
    if profile == "inverse-curvature":
        spacing = p.speed_mps * p.dt_s
        return [
            inverse_curvature_stroke(pts, p.speed_mps, p.inverse_curvature_radius_m, spacing, index)
        ]
    out: list[Segment] = []
    for piece in split_at_cusps(pts, p.cusp_angle_deg):
        path = rounded_path(piece, p.junction_deviation_m)
        la = (p.line_accel_mps2, p.line_accel_min_m) if p.line_accel_mps2 > 0 else None
        prof = plan_speed(
            path, p.speed_mps, p.accel_mps2, p.lateral_accel_fraction, p.grid_step_m, la
        )
        out.append(Motion(STROKE, path, prof, pen=1, stroke=index))
    return out
