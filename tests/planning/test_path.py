"""Corner rounding: tangent continuity, end points kept, deviation bounded, cusps split."""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.planning.path import (
    ARC,
    clean_polyline,
    line_path,
    rounded_path,
    split_at_cusps,
)

from .helpers import star


def _xyz(p: np.ndarray) -> np.ndarray:
    return np.column_stack([p, np.zeros(len(p))])


def test_square_corners_become_arcs_within_deviation() -> None:
    sq = _xyz(np.array([[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]], float))
    path = rounded_path(sq, deviation_m=0.001)
    assert (path.kind == ARC).sum() == 2
    s = np.linspace(0, path.total_length, 20001)
    pos, tan, _ = path.evaluate(s)
    assert np.allclose(pos[0], sq[0]) and np.allclose(pos[-1], sq[-1])
    for corner in sq[1:3]:
        assert np.linalg.norm(pos - corner, axis=1).min() == pytest.approx(0.001, rel=1e-3)
    # tangent is continuous: neighbouring samples differ only by the arc turning
    assert np.abs(np.diff(tan, axis=0)).max() < 1e-2
    assert path.total_length < 0.3


def test_arcs_never_overlap_or_overshoot() -> None:
    zig = _xyz(np.array([[0, 0], [0.01, 0.0], [0.01, 0.002], [0.02, 0.002]]))
    path = rounded_path(zig, deviation_m=0.01)  # the deviation alone would allow huge arcs
    assert np.all(path.length >= -1e-15)
    pos, _, _ = path.evaluate(np.linspace(0, path.total_length, 5001))
    assert np.allclose(pos[-1], zig[-1])
    # stays within the bounding box of the polyline (no overshoot)
    assert pos[:, 1].min() >= -1e-12 and pos[:, 1].max() <= 0.002 + 1e-12


def test_dense_circle_keeps_its_radius() -> None:
    th = np.linspace(0, np.pi, 200)
    circ = _xyz(0.05 * np.column_stack([np.cos(th), np.sin(th)]))
    path = rounded_path(circ, deviation_m=0.0005)
    arc = path.kind == ARC
    assert np.allclose(path.radius[arc], 0.05, rtol=1e-3)
    assert path.total_length == pytest.approx(np.pi * 0.05, rel=1e-4)


def test_split_at_cusps_splits_reversals_only() -> None:
    def turn(deg: float) -> np.ndarray:
        a = np.radians(180 - deg)
        return np.array([[0.1, 0.0], [0.0, 0.0], [0.1 * np.cos(a), 0.1 * np.sin(a)]])

    assert len(split_at_cusps(_xyz(turn(160)), 150.0)) == 2
    assert len(split_at_cusps(_xyz(turn(140)), 150.0)) == 1
    st = _xyz(star(0.06, 0.01))  # the 4 inner tips turn by 167 deg (first/last are ends)
    assert len(split_at_cusps(st, 150.0)) == 5
    assert len(split_at_cusps(st, 179.0)) == 1
    back = _xyz(np.array([[0, 0], [0.1, 0], [0.0, 0.0001]]))
    pieces = split_at_cusps(back, 150.0)
    assert len(pieces) == 2 and np.allclose(pieces[0][-1], pieces[1][0])


def test_clean_polyline_drops_repeats_and_line_path() -> None:
    p = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [1, 0, 0]], float)
    assert len(clean_polyline(p)) == 2
    assert len(clean_polyline(p[:2])) == 1
    path = line_path(np.zeros(3), np.array([0, 0, 0.02]))
    pos, tan, kn = path.evaluate(np.array([0.01]))
    assert np.allclose(pos, [[0, 0, 0.01]]) and np.allclose(tan, [[0, 0, 1]]) and not kn.any()


def test_corner_takes_the_segment_a_straight_neighbour_leaves() -> None:
    # the middle vertex is collinear (no arc), so the corner may use the whole 1 cm segment
    pts = _xyz(np.array([[0.0, 0.0], [0.0, 0.01], [0.0, 0.02], [0.1, 0.02]]))
    path = rounded_path(pts, deviation_m=0.01)
    arc = path.kind == ARC
    assert arc.sum() == 1 and path.radius[arc][0] == pytest.approx(0.01)
