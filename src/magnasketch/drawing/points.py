"""Point lists: a CSV of ``x,y`` points (the paper's Coordinator tool output) split into strokes.

The Coordinator tool wrote evenly spaced points along an SVG outline, in SVG pixels with y down,
with no pen lifts: a jump between sub-paths is just a gap much larger than the usual spacing.
A gap over ``split_factor`` times the median spacing starts a new stroke. A stroke whose ends are
within ``close_factor`` median spacings is closed. A file whose header also has a ``z`` column
(the paper's waypoint files) is taken as board metres with y up, and its lifted rows
(z above the lift threshold) are pen-up moves between strokes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.errors import UserError

_SPLIT = re.compile(r"[,;\s]+")


@dataclass(frozen=True)
class PointList:
    """Strokes in the file's units, and whether y points down (SVG pixels) or up (metres)."""

    strokes: list[np.ndarray]
    y_down: bool
    metres_per_unit: float


def read_points_csv(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(N, 2) points, and the z column (m) when the header names one (a metres, y-up
    waypoint file of the paper), else None."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise UserError(f"cannot read {path}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise UserError(f"{path} is not a text CSV of x,y points") from None
    rows = [ln.strip() for ln in text.splitlines()]
    rows = [ln for ln in rows if ln and not ln.startswith("#")]
    if not rows:
        raise UserError(f"{path} is empty: it should hold one 'x,y' point per line")
    ix, iy, iz = 0, 1, -1
    first = [c.strip().strip('"').lower() for c in _SPLIT.split(rows[0]) if c.strip()]
    if not _is_number(first[0] if first else ""):
        if "x" in first and "y" in first:
            ix, iy = first.index("x"), first.index("y")
        iz = first.index("z") if "z" in first else -1
        rows = rows[1:]
    need = max(ix, iy, iz) + 1
    pts = np.empty((len(rows), 2))
    z = np.zeros(len(rows))
    for k, ln in enumerate(rows):
        cells = [c for c in _SPLIT.split(ln) if c]
        if len(cells) < need:
            raise UserError(f"{path} line {k + 2}: expected x,y numbers, got {ln[:60]!r}")
        try:
            pts[k] = float(cells[ix]), float(cells[iy])
            if iz >= 0:
                z[k] = float(cells[iz])
        except ValueError:
            raise UserError(f"{path} line {k + 2}: {ln[:60]!r} is not a pair of numbers") from None
    if len(pts) < 2:
        raise UserError(f"{path} has fewer than two points: nothing to draw")
    if not (np.isfinite(pts).all() and np.isfinite(z).all()):
        raise UserError(f"{path} has NaN or infinite coordinates: fix or remove those rows")
    return pts, (z if iz >= 0 else None)


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def split_points(pts: np.ndarray, split_factor: float, close_factor: float) -> list[np.ndarray]:
    """Cut a point sequence into strokes at unusually large gaps; close nearly closed strokes."""
    d = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pos = d[d > 0]
    if len(pos) == 0:
        return [pts[:1]]
    med = float(np.median(pos))
    cuts = np.flatnonzero(d > split_factor * med) + 1
    out = []
    for s in np.split(pts, cuts):
        if len(s) >= 4:
            gap = float(np.linalg.norm(s[-1] - s[0]))
            length = float(np.linalg.norm(np.diff(s, axis=0), axis=1).sum())
            if 1e-6 * med < gap <= close_factor * med and length > 10 * close_factor * med:
                s = np.vstack([s, s[:1]])
        out.append(s)
    return out


def point_list(
    path: Path,
    split_factor: float,
    close_factor: float,
    y_down: bool,
    max_abs: float = 1e9,
    lift_z_m: float = 0.002,
) -> PointList:
    """Read and split a point CSV (see module doc). With a z column, rows above ``lift_z_m``
    are pen-up moves: they separate strokes and are not drawn."""
    from magnasketch.drawing.svg import PX_M

    if split_factor <= 1:
        raise UserError("points split factor must be above 1 (median spacings)")
    pts, z = read_points_csv(path)
    if np.abs(pts).max() > max_abs:
        raise UserError(
            f"{path} has coordinates beyond {max_abs:g} (e.g. {np.abs(pts).max():.3g}): "
            "rescale the points to sensible units"
        )
    runs = [pts]
    if z is not None:
        y_down = False
        down = z <= lift_z_m
        edges = np.flatnonzero(np.diff(np.r_[0, down.astype(np.int8), 0]))
        runs = [pts[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= 2]
        if not runs:
            raise UserError(
                f"{path}: every point is lifted above z = {lift_z_m:g} m: nothing drawn"
            )
    strokes = [s for run in runs for s in split_points(run, split_factor, close_factor)]
    return PointList(strokes, y_down, PX_M if y_down else 1.0)
