"""The SVG corpus in svg_corpus/ (files made for these tests): every CSS length unit, text-only
documents, the fill policy, and the one note naming what is not drawn."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.drawing import load_drawing_notes
from magnasketch.drawing.svg import PX_M

CFG = load_config()
CORPUS = Path(__file__).resolve().parent / "svg_corpus"


def _load(name: str, **kw):  # noqa: ANN202
    return load_drawing_notes(str(CORPUS / name), CFG, fit="none", merge_tolerance_m=0.0, **kw)


def _length(strokes) -> float:  # noqa: ANN001
    return float(sum(np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in strokes))


@pytest.mark.parametrize("unit", ["em", "ex", "pct", "pt", "pc", "mm", "cm", "in", "px"])
def test_every_length_unit_loads_at_its_size(unit: str) -> None:
    """Each file is a 16 CSS px icon (1em, 2ex, 12pt, 1pc, 4.2333mm, ...; 100% falls back to the
    viewBox) holding a 12 px square: 12 px on the board at native size."""
    d, notes = _load(f"unit_{unit}.svg")
    x0, y0, x1, y1 = d.bbox_m()
    assert (x1 - x0, y1 - y0) == pytest.approx((12 * PX_M, 12 * PX_M), rel=1e-3)
    # the filled square's outline and the stroked bar (at 3 mm, the bar's ends are within the
    # 1 mm ink line of the square's sides, so those bits of outline are left to the bar's ink)
    assert 2 <= len(d.strokes) <= 3 and not notes


def test_a_text_only_svg_draws_its_text_at_its_place_and_size() -> None:
    """text_only.svg (1 user unit = 1 mm): "HI" from x = 20 (10 + the group's translate), baseline
    y = 60, font-size 40, so capitals 0.7 * 40 = 28 mm high; "mid" centred on x = 150, baseline
    y = 90."""
    from HersheyFonts import HersheyFonts

    d, notes = _load("text_only.svg")
    assert any("2 <text>" in n and "drawn" in n for n in notes)
    mm = [s / 1e-3 for s in d.strokes]  # board mm, y up
    top = max(float(s[:, 1].max()) for s in mm)
    hi = np.concatenate([s for s in mm if s[:, 1].max() > top - 1])  # strokes reaching cap height
    low = np.concatenate([s for s in mm if s[:, 1].max() < top - 20])
    assert np.ptp(hi[:, 1]) == pytest.approx(28, abs=0.3)
    assert hi[:, 1].min() - low[:, 1].min() == pytest.approx(30, abs=0.3)  # baselines 30 apart
    hf = HersheyFonts()
    hf.load_default_font("futural")
    h = hf.all_glyphs["H"]
    bearing = (h.draw_box[0][0] - h.left_offset) * 28 / 21  # H's left side bearing, mm
    mid_centre = (low[:, 0].min() + low[:, 0].max()) / 2
    assert mid_centre - (hi[:, 0].min() - bearing) == pytest.approx(150 - 20, abs=1.5)


def test_a_shape_with_fill_and_stroke_draws_its_outline_once() -> None:
    d, _ = _load("fill_and_stroke.svg")
    assert len(d.strokes) == 1
    assert _length(d.strokes) == pytest.approx(2 * np.pi * 30e-3, rel=0.01)  # 1 unit = 1 mm


def test_a_fill_outline_under_a_stroke_is_drawn_once() -> None:
    """OpenMoji's layers: the yellow disc's outline runs under the black line: drawn once; the
    red square, filled only, is drawn by its outline."""
    d, _ = _load("colour_and_line_layers.svg")
    mm = 72 / 72  # 1 user unit = 1 mm here
    circle = 2 * np.pi * 20 * mm * 1e-3
    square = 4 * 8 * mm * 1e-3
    assert _length(d.strokes) == pytest.approx(circle + square, rel=0.02)


def test_root_level_fill_none_and_stroke_and_invisible_shapes() -> None:
    """Feather's style (fill none, stroke on the root): the strokes are drawn; a shape whose
    stroke is removed has neither and is invisible, so it is left out and named."""
    d, notes = _load("outline_styles.svg")
    mm = 1e-3
    assert _length(d.strokes) == pytest.approx(80 * mm + 2 * np.pi * 15 * mm, rel=0.01)
    (note,) = [n for n in notes if n.startswith("not drawn")]
    assert "1 shape(s) with neither fill nor stroke" in note


def test_what_is_not_drawn_is_named_in_one_note() -> None:
    d, notes = _load("not_drawn.svg")
    (note,) = [n for n in notes if n.startswith("not drawn")]
    for words in ("<image>", "filter", "gradient"):
        assert words in note
    assert len(d.strokes) == 3  # the blurred disc and the gradient square by outline, the line


def test_an_svg_that_draws_nothing_names_why_in_its_error(tmp_path: Path) -> None:
    from magnasketch.errors import UserError

    p = tmp_path / "only_image.svg"
    p.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm">'
        '<image width="5" height="5" href="data:image/png;base64,iVBORw0KGgo="/></svg>'
    )
    with pytest.raises(UserError, match=r"nothing drawable \(1 embedded <image>"):
        load_drawing_notes(str(p), CFG)
