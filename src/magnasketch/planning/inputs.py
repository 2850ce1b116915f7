"""What ``magnasketch plan`` accepts: a reference CSV (ours or the paper's) or any drawing input."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from magnasketch.config import Config
from magnasketch.drawing import Drawing
from magnasketch.errors import UserError
from magnasketch.planning.summary import pen_runs
from magnasketch.reference import PAPER_HEADER, Reference


def is_reference_csv(spec: str) -> bool:
    """True if ``spec`` names a CSV whose header marks a reference (ours or the paper's)."""
    p = Path(spec)
    if p.suffix.lower() != ".csv" or not p.is_file():
        return False
    try:
        with p.open(encoding="utf-8-sig", newline="") as f:
            header = [c.strip() for c in next(csv.reader(f), [])]
    except (OSError, UnicodeDecodeError):
        return False
    # A time column, or the paper's velocity names, mark a timed reference (then read_reference
    # names any missing column); plain x,y CSVs are point lists for the drawing stage.
    return "t" in header or any(c in header for c in PAPER_HEADER[3:])


def load_drawing_input(spec: str, cfg: Config) -> tuple[Drawing, list[str]]:
    """Strokes from anything the drawing stage accepts (strokes.svg, SVG, image, text, shape),
    with the drawing stage's notes for the user (scaled to fit, skipped glyphs, ...)."""
    from magnasketch.drawing import load_drawing_notes

    return load_drawing_notes(spec, cfg)


def strokes_from_reference(ref: Reference) -> Drawing:
    """The pen-down runs of ``ref`` as strokes (x, y in m), in order, for retiming."""
    strokes = tuple(ref.pos[a:b, :2].copy() for a, b in pen_runs(ref.pen))
    if not strokes:
        raise UserError(
            "the reference has no pen-down samples (pen = 1 or z <= 0): nothing to retime"
        )
    return Drawing(strokes=strokes)


def velocity_mismatch(ref: Reference) -> float:
    """How far the velocity columns are from the positions' finite difference: the ratio of the
    median speed implied by the positions to the median speed in the columns (1 = consistent)."""
    if len(ref) < 3:
        return 1.0
    fd = np.linalg.norm(np.gradient(ref.pos, ref.dt, axis=0), axis=1)
    col = np.linalg.norm(ref.vel, axis=1)
    moving = fd > 1e-6
    if not moving.any():
        return 1.0
    return float(np.median(fd[moving]) / max(np.median(col[moving]), 1e-12))


def with_fd_velocity(ref: Reference) -> Reference:
    """``ref`` with velocity and acceleration recomputed from its positions (central differences)."""
    vel = np.gradient(ref.pos, ref.dt, axis=0)
    acc = np.gradient(vel, ref.dt, axis=0)
    return Reference(
        t=ref.t,
        pos=ref.pos,
        vel=vel,
        acc=acc,
        yaw=ref.yaw,
        pen=ref.pen,
        euler=ref.euler,
        rates=ref.rates,
    )
