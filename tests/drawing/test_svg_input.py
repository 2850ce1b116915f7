"""Reading SVG files: geometry features, physical size, skipped elements, hostile input, fuzz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from magnasketch.drawing import load_drawing, load_drawing_notes
from magnasketch.errors import UserError

from .helpers import CFG, load_or_one_line_error, svg, write

EXAMPLES = Path(__file__).resolve().parents[2] / "src" / "magnasketch" / "examples"


def test_transforms_use_viewbox_and_units_keep_native_size_with_fit_none(tmp_path: Path) -> None:
    # viewBox 0..100 on a 100 mm page: 1 unit = 1 mm; the rect is scaled x2 by its group
    body = (
        '<defs><path id="seg" d="M 0 0 L 10 0"/></defs>'
        '<g transform="translate(10,10) scale(2)"><rect x="0" y="0" width="10" height="5"/></g>'
        '<use xlink:href="#seg" x="50" y="80"/>'
    )
    d = load_drawing(str(write(tmp_path / "a.svg", svg(body))), CFG, fit="none")
    assert len(d.strokes) == 2
    x0, y0, x1, y1 = d.bbox_m()
    # content spans x 10..60 mm, y 10..80 mm (y down), centred on the board
    assert x1 - x0 == pytest.approx(0.050, abs=1e-6)
    assert y1 - y0 == pytest.approx(0.070, abs=1e-6)
    lengths = sorted(np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in d.strokes)
    assert lengths == pytest.approx([0.010, 0.060], abs=1e-6)
    rect = max(d.strokes, key=len)
    # y-down SVG: the rect (top of the page) ends up above the segment on the y-up board
    seg = min(d.strokes, key=len)
    assert rect[:, 1].min() > seg[:, 1].max()


def test_curves_arcs_circles_and_fills_become_outlines(tmp_path: Path) -> None:
    body = (
        '<circle cx="50" cy="50" r="20" fill="red"/>'
        '<path d="M 10 90 A 10 10 0 0 1 30 90" fill="none" stroke="black"/>'
        '<ellipse cx="50" cy="50" rx="40" ry="10"/>'
        '<polygon points="0,0 10,0 10,10"/><polyline points="80,80 90,90 95,80"/>'
    )
    d = load_drawing(str(write(tmp_path / "c.svg", svg(body))), CFG, fit="none")
    assert len(d.strokes) == 5
    circle = next(
        s
        for s in d.strokes
        if np.ptp(s[:, 0]) == pytest.approx(0.040, abs=1e-4)
        and np.ptp(s[:, 1]) == pytest.approx(0.040, abs=1e-4)
    )
    c = (circle.min(axis=0) + circle.max(axis=0)) / 2
    r = np.linalg.norm(circle - c, axis=1)
    assert r == pytest.approx(0.020, abs=2e-5)  # curve cut finely (0.2 mm segments)
    assert np.allclose(circle[0], circle[-1])


def test_symbols_are_drawn_only_where_used(tmp_path: Path) -> None:
    body = (
        '<symbol id="sq"><rect x="0" y="0" width="10" height="10"/></symbol>'
        '<use xlink:href="#sq" x="40" y="40"/><use xlink:href="#sq" x="70" y="10"/>'
    )
    d = load_drawing(str(write(tmp_path / "s.svg", svg(body))), CFG, fit="none")
    assert len(d.strokes) == 2
    x0, y0, x1, y1 = d.bbox_m()
    assert (x1 - x0, y1 - y0) == pytest.approx((0.040, 0.040), abs=1e-6)


def test_hidden_elements_skipped_and_images_reported(tmp_path: Path) -> None:
    body = (
        '<line x1="0" y1="0" x2="100" y2="0"/>'
        '<circle cx="50" cy="50" r="20" style="display:none"/>'
        '<circle cx="50" cy="50" r="10" visibility="hidden"/>'
        '<g style="display:none"><line x1="0" y1="0" x2="100" y2="100"/></g>'
        '<image x="0" y="0" width="10" height="10" href="data:image/png;base64,AAAA"/>'
    )
    d, notes = load_drawing_notes(str(write(tmp_path / "h.svg", svg(body))), CFG)
    assert len(d.strokes) == 1
    assert any(n.startswith("not drawn: ") and "<image>" in n for n in notes)


def test_bundled_cat_example_draws(tmp_path: Path) -> None:
    d = load_drawing("example:cat", CFG)
    same = load_drawing(str(EXAMPLES / "cat.svg"), CFG)
    assert all(np.array_equal(a, b) for a, b in zip(d.strokes, same.strokes, strict=True))
    with pytest.raises(UserError, match="unknown example.*cat, cloud"):
        load_drawing("example:dog", CFG)
    (cloud,) = load_drawing("example:cloud", CFG).strokes  # the paper's cloud, one outline
    assert np.ptp(cloud[:, 0]) / np.ptp(cloud[:, 1]) == pytest.approx(0.45 / 0.315, rel=0.01)
    assert 10 <= len(d.strokes) <= 30
    x0, y0, x1, y1 = d.bbox_m()
    assert y1 - y0 == pytest.approx(0.26, abs=1e-6)  # fills the drawable height
    assert x0 >= -0.18 - 1e-9 and x1 <= 0.18 + 1e-9


BOMB = """<?xml version="1.0"?>
<!DOCTYPE svg [ <!ENTITY a "aaaaaaaaaa"> <!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"> ]>
<svg xmlns="http://www.w3.org/2000/svg"><desc>&c;</desc><line x1="0" y1="0" x2="1" y2="1"/></svg>"""
EXTERNAL = """<?xml version="1.0"?>
<!DOCTYPE svg [ <!ENTITY xxe SYSTEM "file:///etc/passwd"> ]>
<svg xmlns="http://www.w3.org/2000/svg"><desc>&xxe;</desc><line x1="0" y1="0" x2="1" y2="1"/></svg>"""


@pytest.mark.parametrize(
    ("text", "words"),
    [
        (BOMB, "entities"),
        (EXTERNAL, "entities"),
        (svg('<line x1="0" y1="0" x2="10" y2="10"/>')[:-20], "not well-formed"),
        ("<svg xmlns='http://www.w3.org/2000/svg'><line x1='0' y1='0' x2='1'", "not well-formed"),
        (svg('<text x="1" y="1">  </text>'), "nothing drawable"),
        (svg(""), "nothing drawable"),
        ("<html><body/></html>", "not an SVG"),
        (svg('<path d="M 0 0 L 1e300 1e300 L 1e300 -1e300"/>'), "beyond"),
    ],
)
def test_bad_svgs_raise_one_line_user_errors(tmp_path: Path, text: str, words: str) -> None:
    p = write(tmp_path / "bad.svg", text)
    with pytest.raises(UserError) as e:
        load_drawing(str(p), CFG)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_nan_tokens_never_reach_the_strokes(tmp_path: Path) -> None:
    for body in ('<polyline points="0,0 nan,5 10,10"/>', '<path d="M 0 0 L NaN 5 L 10 10"/>'):
        try:
            d = load_drawing(str(write(tmp_path / "n.svg", svg(body))), CFG)
        except UserError:
            continue
        assert all(np.isfinite(s).all() for s in d.strokes)


VALID = svg(
    '<path d="M 10 10 C 20 0 30 20 40 10 L 50 50 Z"/><circle cx="70" cy="70" r="10"/>'
    '<g transform="rotate(30 50 50)"><rect x="20" y="60" width="30" height="10"/></g>'
)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.data())
def test_fuzzed_svgs_give_a_drawing_or_a_user_error(tmp_path: Path, data) -> None:
    raw = bytearray(VALID.encode())
    for _ in range(data.draw(st.integers(1, 6))):
        op = data.draw(st.sampled_from(["cut", "flip", "insert", "delete"]))
        i = data.draw(st.integers(0, len(raw) - 1))
        if op == "cut":
            raw = raw[:i]
        elif op == "flip":
            raw[i] = data.draw(st.integers(0, 255))
        elif op == "insert":
            raw[i:i] = data.draw(
                st.sampled_from([b"<", b"nan", b"1e999", b"-", b"&", b'"', b"]]>"])
            )
        else:
            del raw[i : i + data.draw(st.integers(1, 20))]
        if not raw:
            raw = bytearray(b"<")
    d = load_or_one_line_error(tmp_path / "fuzz.svg", bytes(raw))
    if d is None:
        return
    x0, y0, x1, y1 = d.bbox_m()
    assert -0.2 <= x0 and x1 <= 0.2 and -0.15 <= y0 and y1 <= 0.15
