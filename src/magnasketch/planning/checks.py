"""Checking planning settings and drawings before planning: one clear UserError per problem."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from magnasketch.config import Config, PlanningConfig
from magnasketch.drawing import Drawing
from magnasketch.errors import UserError

PROFILES = ("trapezoid", "finite-difference", "inverse-curvature")
PROFILE_ALIASES = {
    "trapezoid": "trapezoid",
    "trap": "trapezoid",
    "junction": "trapezoid",
    "finite-difference": "finite-difference",
    "fd": "finite-difference",
    "inverse-curvature": "inverse-curvature",
    "curvature": "inverse-curvature",
    "ic": "inverse-curvature",
}
DT_RANGE_S = (0.001, 0.1)


def profile_name(name: str) -> str:
    """The canonical profile name for ``name`` (or an alias), else a UserError."""
    key = name.strip().lower().replace("_", "-")
    if key not in PROFILE_ALIASES:
        raise UserError(f"unknown speed profile {name!r}: choose one of {', '.join(PROFILES)}")
    return PROFILE_ALIASES[key]


def planning_settings(cfg: Config, **overrides: Any) -> PlanningConfig:
    """``cfg.planning`` with ``overrides`` (PlanningConfig field names) applied and checked.

    An ``accel_mps2`` given without ``line_accel_mps2`` bounds every acceleration: the
    straight-line allowance (``line_accel_mps2``) is then off unless given as well."""
    p = cfg.planning
    names = {f.name for f in dataclasses.fields(p)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise UserError(
            f"unknown planning setting(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}"
        )
    given = {k: v for k, v in overrides.items() if v is not None}
    if "accel_mps2" in given and "line_accel_mps2" not in given:
        given["line_accel_mps2"] = 0.0  # an explicit acceleration limit bounds the lines too
    if given:
        p = dataclasses.replace(p, **given)
    check_settings(p)
    travel = cfg.model.arm_travel_vertical_m
    if cfg.model.contact == "compliant" and p.preload_m >= travel:
        raise UserError(
            f"planning.preload_m {p.preload_m:g} m is at or beyond the stylus arm's travel "
            f"({travel:g} m): the arm would press on its end stop; use a smaller preload"
        )
    return p


def check_settings(p: PlanningConfig) -> None:
    """Raise a UserError naming the first setting that is out of range."""
    positive = {
        "speed_mps": p.speed_mps,
        "accel_mps2": p.accel_mps2,
        "transit_speed_mps": p.transit_speed_mps,
        "lift_speed_mps": p.lift_speed_mps,
        "lift_height_m": p.lift_height_m,
        "grid_step_m": p.grid_step_m,
        "inverse_curvature_radius_m": p.inverse_curvature_radius_m,
    }
    for name, v in positive.items():
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise UserError(f"planning.{name} must be a positive number, got {v!r}")
    non_negative = {
        "preload_m": p.preload_m,
        "dwell_s": p.dwell_s,
        "hold_s": p.hold_s,
        "junction_deviation_m": p.junction_deviation_m,
        "min_segment_m": p.min_segment_m,
        "smoothing_s": p.smoothing_s,
        "touch_zone_m": p.touch_zone_m,
        "lift_corner_m": p.lift_corner_m,
        "line_accel_mps2": p.line_accel_mps2,
        "line_accel_min_m": p.line_accel_min_m,
    }
    for name, v in non_negative.items():
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise UserError(f"planning.{name} must be zero or positive, got {v!r}")
    lo, hi = DT_RANGE_S
    if not (isinstance(p.dt_s, int | float) and lo <= p.dt_s <= hi):
        raise UserError(f"planning.dt_s must be between {lo} and {hi} s, got {p.dt_s!r}")
    if not 0 < p.lateral_accel_fraction < 1:
        raise UserError(
            f"planning.lateral_accel_fraction must be between 0 and 1, got {p.lateral_accel_fraction!r}"
        )
    if not 0 < p.cusp_angle_deg <= 180:
        raise UserError(f"planning.cusp_angle_deg must be in (0, 180], got {p.cusp_angle_deg!r}")
    profile_name(p.profile)


def check_drawing(drawing: Drawing, cfg: Config, check_board: bool = True) -> list[np.ndarray]:
    """The drawing's strokes as float (N, 2) arrays, after checking they can be planned.

    Refuses an empty drawing, strokes with NaN/inf or of the wrong shape, and (unless
    ``check_board`` is False) points outside the board ``cfg.board`` (centred, metres).
    """
    strokes = [np.asarray(s, dtype=float) for s in drawing.strokes]
    strokes = [s for s in strokes if s.size]
    if not strokes:
        raise UserError("the drawing has no strokes: nothing to plan; check the input")
    half_w, half_h = cfg.board.width_m / 2, cfg.board.height_m / 2
    for i, s in enumerate(strokes):
        if s.ndim != 2 or s.shape[1] != 2:
            raise UserError(
                f"stroke {i} has shape {s.shape}: strokes must be (N, 2) arrays of x, y"
            )
        if not np.isfinite(s).all():
            raise UserError(f"stroke {i} contains NaN or infinite coordinates")
        if check_board:
            out = (np.abs(s[:, 0]) > half_w + 1e-9) | (np.abs(s[:, 1]) > half_h + 1e-9)
            if out.any():
                x, y = s[np.argmax(out)]
                raise UserError(
                    f"stroke {i} leaves the board at ({x:.3f}, {y:.3f}) m; the board spans "
                    f"x ±{half_w:.3f}, y ±{half_h:.3f} m (centred): scale the drawing or set "
                    "board.width_m/height_m"
                )
    return strokes
