"""Drawings and checks shared by the planning tests."""

from __future__ import annotations

import numpy as np

from magnasketch.drawing import Drawing
from magnasketch.planning.summary import pen_runs
from magnasketch.reference import Reference


def star(r_out: float = 0.06, r_in: float = 0.025, n: int = 5) -> np.ndarray:
    """A closed star polygon (sharp corners), metres."""
    ang = np.pi / 2 + np.arange(2 * n + 1) * np.pi / n
    r = np.where(np.arange(2 * n + 1) % 2 == 0, r_out, r_in)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang)])


def figure8(n: int = 400, a: float = 0.12, b: float = 0.06) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi, n)
    return np.column_stack([a * np.sin(th), b * np.sin(2 * th)])


def sample_drawing() -> Drawing:
    """Four strokes: a dense curve, a polygon with sharp corners, a zig-zag with cusps, a line."""
    zig = np.array([[-0.15, -0.12], [-0.10, -0.05], [-0.14, -0.12], [-0.08, -0.06]])
    line = np.array([[0.05, -0.12], [0.17, -0.12]])
    return Drawing(strokes=(figure8(), star() + [0.1, 0.06], zig, line))


def walk_stroke(samples_xy: np.ndarray, stroke: np.ndarray, tol: float) -> bool:
    """True if every stroke vertex comes within ``tol`` of the sampled path, in order."""
    seg_a, seg_b = samples_xy[:-1], samples_xy[1:]
    d = seg_b - seg_a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-30)
    j = 0
    for v in stroke:
        u = np.clip(np.einsum("ij,ij->i", v - seg_a[j:], d[j:]) / dd[j:], 0, 1)
        dist = np.linalg.norm(seg_a[j:] + u[:, None] * d[j:] - v, axis=1)
        hit = np.nonzero(dist <= tol)[0]
        if len(hit) == 0:
            return False
        j += int(hit[0])
    return True


def strokes_in_order(ref: Reference, drawing: Drawing, tol: float) -> bool:
    """Each pen-down run of ``ref`` traverses the matching stroke completely, from start to end."""
    runs = pen_runs(ref.pen)
    if len(runs) != len(drawing.strokes):
        return False
    for (a, b), stroke in zip(runs, drawing.strokes, strict=True):
        xy = ref.pos[a:b, :2]
        if np.linalg.norm(xy[0] - stroke[0]) > 1e-9 or np.linalg.norm(xy[-1] - stroke[-1]) > 1e-4:
            return False
        if len(xy) > 1 and not walk_stroke(xy, stroke, tol):
            return False
    return True
