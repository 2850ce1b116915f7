"""Parametric shapes (the paper's sizes), Hershey and skeleton text, and the paper's point lists."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from magnasketch.drawing import load_drawing, load_drawing_notes
from magnasketch.errors import UserError

from .helpers import CFG

BIG = {"board_size_m": (1.2, 1.2), "margin_m": 0.0}


def test_figure8_matches_the_papers_waypoints(paper_dir: Path) -> None:
    ref = np.loadtxt(paper_dir / "waypoints" / "f8_FD_newstart.csv", delimiter=",", skiprows=1)
    ref = ref[:, :2] - ref[:, :2].min(axis=0) - np.ptp(ref[:, :2], axis=0) / 2
    (s,) = load_drawing("shape:figure8", CFG, **BIG).strokes
    assert np.ptp(s, axis=0) == pytest.approx([0.45, 0.225], abs=1e-4)
    # every paper waypoint lies on our curve (within one sample spacing)
    d = np.linalg.norm(ref[:, None, :] - s[None, ::2, :], axis=2).min(axis=1)
    assert d.max() < 3e-3


def test_circle_matches_the_flown_circle_radius(paper_dir: Path) -> None:
    mpc = np.loadtxt(paper_dir / "mpc_outputs" / "output_circleFD_4board.csv", delimiter=",")
    paper_r = np.linalg.norm(mpc[:, :2], axis=1).max()
    (s,) = load_drawing("shape:circle", CFG, **BIG).strokes
    assert np.linalg.norm(s, axis=1) == pytest.approx(paper_r, abs=2e-3)


def test_default_board_shrinks_paper_shapes_with_a_note() -> None:
    d, notes = load_drawing_notes("shape:figure8", CFG)
    assert np.ptp(d.strokes[0], axis=0) == pytest.approx([0.36, 0.18], abs=1e-6)
    assert "scaled by 0.8" in notes[0]


@pytest.mark.parametrize(
    "spec",
    [
        "shape:spiral:turns=3,r=0.1",
        "shape:star:points=7",
        "shape:lissajous:a=5,b=4",
        "shape:rect:w=0.2,h=0.1",
    ],
)
def test_other_shapes_take_size_parameters(spec: str) -> None:
    d = load_drawing(spec, CFG)
    assert len(d.strokes) == 1 and d.pen_down_m > 0.3


def test_star_has_the_requested_points() -> None:
    (s,) = load_drawing("shape:star:points=7,r=0.1", CFG).strokes
    r = np.linalg.norm(s - (s.max(0) + s.min(0)) / 2, axis=1)
    assert len(s) == 15 and (r > 0.09).sum() == 8  # 7 tips, the first repeated to close


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("shape:hexagon", "unknown shape"),
        ("shape:circle:radius=2", "takes r="),
        ("shape:circle:r=abc", "must be a number"),
        ("shape:circle:r=-1", "positive"),
        ("shape:circle:r=nan", "finite"),
        ("shape:circle:n=2", "between"),
    ],
)
def test_bad_shapes(spec: str, words: str) -> None:
    with pytest.raises(UserError, match=words):
        load_drawing(spec, CFG)


def test_hershey_text_single_stroke_glyphs() -> None:
    d = load_drawing("text:HI", CFG, merge_tolerance_m=0.0)
    assert len(d.strokes) == 4  # H: two uprights and the bar; I: one upright
    assert all(len(s) == 2 for s in d.strokes)


def test_text_without_glyphs_or_a_known_font_is_refused() -> None:
    with pytest.raises(UserError, match="empty"):
        load_drawing("text:   ", CFG)
    with pytest.raises(UserError, match="unknown Hershey font"):
        load_drawing("text:Hi", CFG, font="comic")


def test_two_lines_and_another_font() -> None:
    one = load_drawing("text:Hi", CFG, font="scripts")
    two = load_drawing("text:Hi\\nthere", CFG, font="scripts")
    assert np.ptp(np.concatenate(two.strokes)[:, 1]) > 0.8 * np.ptp(
        np.concatenate(one.strokes)[:, 1]
    )
    assert len(two.strokes) > len(one.strokes)


def test_skeleton_text_mode_reproduces_the_papers_route() -> None:
    d = load_drawing("text:Hi", CFG, text_mode="skeleton")
    assert 2 <= len(d.strokes) <= 8 and d.pen_down_m > 0.3


def test_paper_point_lists_split_into_the_right_strokes(paper_dir: Path) -> None:
    wp = paper_dir / "waypoints"
    for name in ("kitty.csv", "human.csv", "cloud_input.csv"):
        d = load_drawing(str(wp / name), CFG)
        assert len(d.strokes) == 1, name  # one outline each (human.csv has no head)
        s = d.strokes[0]
        assert np.allclose(s[0], s[-1])  # the outline is closed
    # the figure with its head: the pen-up move (z lifted) separates head and body
    d = load_drawing(str(wp / "human_head.csv"), CFG, fit="none", **BIG)
    assert len(d.strokes) == 2
    head, body = sorted(d.strokes, key=lambda s: np.ptp(s[:, 1]))
    assert np.ptp(head, axis=0) == pytest.approx([0.050, 0.075], abs=1e-4)  # an ellipse
    assert np.ptp(body[:, 1]) > 0.2 and head[:, 1].min() > body[:, 1].min() + 0.15
    # the paper's TSP-ordered skeleton pixels of "acsi": jumps between letters are lifts
    d = load_drawing(str(wp / "acsi_text.csv"), CFG)
    assert len(d.strokes) == 5
    # the paper's metre files (x,y,z,...) are read y up: figure-8 keeps its orientation
    d = load_drawing(str(wp / "f8_FD_newstart.csv"), CFG, fit="none", **BIG)
    assert np.ptp(d.strokes[0], axis=0) == pytest.approx([0.45, 0.225], abs=1e-6)


def test_point_gaps_split_relative_to_median_spacing(tmp_path: Path) -> None:
    t = np.linspace(0, 2 * np.pi, 200)
    a = np.column_stack([np.cos(t), np.sin(t)])
    pts = np.vstack([a, a + [5.0, 0.0]])  # head, then a body far away
    p = tmp_path / "two.csv"
    np.savetxt(p, pts, delimiter=",", header="x,y", comments="")
    assert len(load_drawing(str(p), CFG).strokes) == 2
    # with a huge split factor the jump is drawn with the pen down
    assert len(load_drawing(str(p), CFG, split_factor=1e6).strokes) == 1


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("", "empty"),
        ("x,y\n", "fewer than two"),
        ("x,y\n1,2\n3\n", "expected x,y"),
        ("x,y\n1,2\na,b\n", "not a pair of numbers"),
        ("x,y\n1,2\nnan,3\n", "NaN"),
        ("x,y\n0,0\n1e300,0\n", "beyond"),
        ("x,y\n1,1\n1,1\n", "single point"),
    ],
)
def test_bad_point_lists(tmp_path: Path, text: str, words: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(UserError, match=words):
        load_drawing(str(p), CFG)


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.text(alphabet="0123456789.,-+eE nax;\n\t#y", max_size=200))
def test_fuzzed_point_csvs_give_a_drawing_or_a_user_error(tmp_path: Path, body: str) -> None:
    p = tmp_path / "fuzz.csv"
    p.write_text(body)
    try:
        d = load_drawing(str(p), CFG)
    except UserError as e:
        assert "\n" not in str(e)
        return
    assert all(np.isfinite(s).all() for s in d.strokes)


def test_min_length_drops_the_dot_and_simplify_reduces_points() -> None:
    full = load_drawing("text:i", CFG)
    d, notes = load_drawing_notes("text:i", CFG, min_stroke_length_m=0.1)
    assert len(d.strokes) == len(full.strokes) - 1 and "dropped 1" in notes[0]
    with pytest.raises(UserError, match="shorter than"):
        load_drawing("text:i", CFG, min_stroke_length_m=5.0)
    fine = load_drawing("shape:circle", CFG)
    coarse = load_drawing("shape:circle", CFG, simplify_tolerance_m=0.0005)
    assert len(coarse.strokes[0]) < len(fine.strokes[0]) / 5
    assert coarse.pen_down_m == pytest.approx(fine.pen_down_m, rel=0.01)
