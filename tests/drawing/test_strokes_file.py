"""strokes.svg round trip, order kept, readable by vpype; preview PNG; board fitting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from magnasketch.drawing import (
    Drawing,
    load_drawing,
    read_strokes_svg,
    write_preview_png,
    write_strokes_svg,
)
from magnasketch.drawing.placement import fit_to_board
from magnasketch.errors import UserError

from .helpers import CFG, load_or_one_line_error


def _drawing() -> Drawing:
    rng = np.random.default_rng(1)
    strokes = tuple(rng.uniform(-0.15, 0.12, (rng.integers(2, 30), 2)) for _ in range(25))
    return Drawing(strokes=strokes, board_size_m=(0.4, 0.3))


def test_round_trip_keeps_strokes_and_order_within_a_micron(tmp_path: Path) -> None:
    d = _drawing()
    p = tmp_path / "strokes.svg"
    write_strokes_svg(d, p)
    back = read_strokes_svg(p)
    assert back.board_size_m == d.board_size_m
    assert len(back.strokes) == len(d.strokes)
    for a, b in zip(d.strokes, back.strokes, strict=True):
        assert a.shape == b.shape and np.abs(a - b).max() < 1e-6
    # going through load_drawing does not refit or reorder our own file
    again = load_drawing(str(p), CFG, board_size_m=(1.0, 1.0), order="2opt")
    assert all(np.array_equal(a, b) for a, b in zip(back.strokes, again.strokes, strict=True))


def test_vpype_reads_the_same_strokes_in_the_same_order(tmp_path: Path) -> None:
    import vpype as vp

    d = _drawing()
    p = tmp_path / "strokes.svg"
    write_strokes_svg(d, p)
    lc, w, h = vp.read_svg(str(p), quantization=0.1, crop=False)
    assert (w, h) == pytest.approx((400 * 96 / 25.4, 300 * 96 / 25.4))
    assert len(lc) == len(d.strokes)
    mm = 25.4 / 96
    for line, s in zip(lc, d.strokes, strict=True):
        x = line.real * mm / 1000 - 0.2
        y = 0.15 - line.imag * mm / 1000
        assert np.abs(np.column_stack([x, y]) - s).max() < 1e-6


def test_reading_a_foreign_svg_as_strokes_file_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "x.svg"
    p.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg"><line x1="0" y1="0" x2="1" y2="1"/></svg>'
    )
    with pytest.raises(UserError, match="not a magnasketch strokes.svg"):
        read_strokes_svg(p)


def test_preview_is_a_png_and_write_is_atomic(tmp_path: Path) -> None:
    d = _drawing()
    p = tmp_path / "p.png"
    write_preview_png(d, p, start_m=(0.0, 0.0))
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [f.name for f in tmp_path.iterdir()] == ["p.png"]  # no temp file left behind


def test_fit_contain_keeps_aspect_fills_drawable_area_and_flips_y() -> None:
    tri = np.array([[0.0, 0.0], [200.0, 0.0], [0.0, 50.0]])  # y down: the apex is BELOW
    (out,) = fit_to_board([tri], (0.4, 0.3), 0.02, y_down=True, metres_per_unit=1.0)
    w, h = np.ptp(out, axis=0)
    assert w == pytest.approx(0.36) and h == pytest.approx(0.09)
    assert out[2, 1] < out[0, 1]  # y-down input: larger y is lower on the board
    assert out.mean(axis=0)[0] == pytest.approx(-0.06)  # bbox centred, not the centroid


def test_rotation_and_fit_none_and_shrink() -> None:
    seg = np.array([[0.0, 0.0], [0.1, 0.0]])
    (r,) = fit_to_board(
        [seg], (0.4, 0.3), 0.0, y_down=False, metres_per_unit=1.0, fit="none", rotate_deg=90
    )
    assert np.ptp(r[:, 0]) == pytest.approx(0.0, abs=1e-12) and np.ptp(r[:, 1]) == pytest.approx(
        0.1
    )
    assert r[1, 1] > r[0, 1]  # counter-clockwise: +x turns into +y
    big = np.array([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(UserError, match="larger than"):
        fit_to_board([big], (0.4, 0.3), 0.0, y_down=False, metres_per_unit=1.0, fit="none")
    notes: list[str] = []
    (s,) = fit_to_board(
        [big], (0.4, 0.3), 0.0, y_down=False, metres_per_unit=1.0, fit="shrink", notes=notes
    )
    assert np.ptp(s[:, 0]) == pytest.approx(0.4) and "scaled by 0.4" in notes[0]
    (k,) = fit_to_board([seg], (0.4, 0.3), 0.0, y_down=False, metres_per_unit=1.0, fit="shrink")
    assert np.ptp(k[:, 0]) == pytest.approx(0.1)  # fits: native size kept


def test_bad_board_settings_are_refused() -> None:
    with pytest.raises(UserError, match="margin"):
        load_drawing("shape:circle", CFG, margin_m=0.2)
    with pytest.raises(UserError, match="board size"):
        load_drawing("shape:circle", CFG, board_size_m=(0.0, 0.3))
    with pytest.raises(UserError, match="unknown drawing option"):
        load_drawing("shape:circle", CFG, colour="red")


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.data())
def test_fuzzed_strokes_files_read_back_or_fail_with_one_line(tmp_path: Path, data) -> None:
    from magnasketch.drawing.strokes_svg import strokes_svg_text

    raw = bytearray(strokes_svg_text(_drawing()).encode())
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(raw) - 1))
        op = data.draw(st.sampled_from(["cut", "flip", "insert"]))
        if op == "cut":
            raw = raw[: max(i, 1)]
        elif op == "flip":
            raw[i] = data.draw(st.integers(32, 126))
        else:
            raw[i:i] = data.draw(st.sampled_from([b"nan", b"1e999", b",", b" ", b"-", b'"']))
    load_or_one_line_error(tmp_path / "s.svg", bytes(raw))
