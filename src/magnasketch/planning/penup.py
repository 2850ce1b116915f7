"""Pen-up moves: lift from a stroke end, travel at lift height, lower onto the next stroke start.

One continuous motion from rest to rest through the polyline
``end (z_down) -> end (z_zone) -> end (z_up) -> start (z_up) -> start (z_zone) -> start (z_down)``:

* within the touch zone (below ``touch_zone_m`` above the board, where the compliant arm may
  still touch) the stylus moves vertically at ``lift_speed_mps``;
* above it, and along the travel, the limit is ``transit_speed_mps``;
* the two corners at lift height are rounded by arcs (at most ``lift_corner_m`` from the
  corner), so the motion does not stop there; the arcs stay above the touch zone.

The returned parts tell which stretch is the lift ramp, the level travel and the lowering ramp.
"""

from __future__ import annotations

import numpy as np

from magnasketch.config import PlanningConfig
from magnasketch.planning.path import LINE, Path, rounded_path, split_at_cusps
from magnasketch.planning.profile import plan_speed
from magnasketch.planning.segments import LIFT, LOWER, TRANSIT, Motion


def _caps(path: Path, z_zone: float, p: PlanningConfig) -> np.ndarray:
    """Per-primitive speed limit: slow where a primitive dips into the touch zone (the arcs at
    lift height turn monotonically in z, so their end points bound them)."""
    ends = np.concatenate([path.s0, path.s0 + path.length])
    z = path.evaluate(ends)[0][:, 2].reshape(2, -1)
    return np.where(z.min(axis=0) < z_zone - 1e-9, p.lift_speed_mps, p.transit_speed_mps)


def _parts(path: Path, z_up: float) -> tuple[tuple[str, float, float], ...]:
    """(kind, s_start, s_end) of the lift ramp, the level travel and the lowering ramp."""
    level = (
        (path.kind == LINE)
        & (np.abs(path.e1[:, 2]) < 1e-12)
        & (np.abs(path.p0[:, 2] - z_up) < 1e-9)
    )
    total = path.total_length
    if not level.any():
        return ((LIFT, 0.0, total),) if path.e1[0, 2] > 0 else ((LOWER, 0.0, total),)
    k = int(np.argmax(level))
    a, b = float(path.s0[k]), float(path.s0[k] + path.length[k])
    return ((LIFT, 0.0, a), (TRANSIT, a, b), (LOWER, b, total))


def vertical_points(xy: np.ndarray, z_from: float, z_to: float, z_zone: float) -> np.ndarray:
    """A vertical polyline at ``xy`` with a vertex where it crosses the touch-zone height."""
    zs = [z_from]
    if min(z_from, z_to) < z_zone < max(z_from, z_to):
        zs.append(z_zone)
    zs.append(z_to)
    return np.array([[xy[0], xy[1], z] for z in zs])


def pen_up_motions(
    end_xy: np.ndarray | None, start_xy: np.ndarray | None, p: PlanningConfig
) -> list[Motion]:
    """Motions from ``end_xy`` on the board to ``start_xy`` on the board via lift height.

    ``end_xy`` None: only lower from lift height onto ``start_xy`` (the first touch-down);
    ``start_xy`` None: only lift from ``end_xy`` (after the last stroke).
    """
    z_down, z_up = -p.preload_m, p.lift_height_m
    z_zone = min(p.touch_zone_m, z_up)
    pts = []
    if end_xy is not None:
        pts.extend(vertical_points(end_xy, z_down, z_up, z_zone))
    if start_xy is not None:
        lower = vertical_points(start_xy, z_up, z_down, z_zone)
        if pts and np.linalg.norm(lower[0] - pts[-1]) <= 1e-12:
            lower = lower[1:]
        pts.extend(lower)
    poly = np.array(pts)
    out = []
    for piece in split_at_cusps(poly, 150.0):
        path = rounded_path(piece, p.lift_corner_m)
        prof = plan_speed(
            path, _caps(path, z_zone, p), p.accel_mps2, p.lateral_accel_fraction, p.grid_step_m
        )
        out.append(Motion("penup", path, prof, pen=0, parts=_parts(path, z_up)))
    return out
