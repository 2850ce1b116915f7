"""The corpus in corpus/ (files made for these tests) against what headless chromium renders.

One browser screenshots every file at ``K`` x its size; our polylines for the same file (page
px, before fitting to the board) are drawn one pixel wide, and both pictures must agree within
the ink width on the board (``sim.ink_width_m`` at the scale the default board gives): every
line of ours on the browser's ink, and all the browser's ink within reach of ours (half the
stroke width for stroked lines, half the spacing for hatching), extents included. Strokes are
compared with the browser's dark pixels, fills drawn by their outline with its colour edges.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from magnasketch.drawing.svg import read_svg_polylines

from .browser_compare import K, browser_pixels, mismatch, ours_pixels, screenshots
from .helpers import CFG

CORPUS = Path(__file__).resolve().parent / "corpus"
SIZE = (120, 120)  # every corpus file is 120 x 120 px
DRAWABLE = (0.36, 0.26)  # the default board less its margins (m)
M_PER_PX = min(DRAWABLE[0] / SIZE[0], DRAWABLE[1] / SIZE[1])
TOL = CFG.sim.ink_width_m / M_PER_PX * K  # the ink width in screenshot pixels
HATCH_M = 0.008
# file: (browser pixels to compare, reach in screenshot px, read options)
CASES = {
    "clip_rect.svg": ("dark", K, {}),
    "clip_group_transform.svg": ("dark", K, {}),
    "clip_bbox_rule.svg": ("dark", K, {}),
    "symbol_use.svg": ("dark", K * 0.75, {}),  # strokes 0.5 x the symbol scale (2.5, 3)
    "nested_svg.svg": ("dark", K, {}),
    "root_crop.svg": ("dark", K * 100 / 60 / 2, {}),
    "use_clip.svg": ("dark", K * 1.1, {}),
    "fill_stroke.svg": ("dark", K, {}),
    "fill_only.svg": ("edges", 1.0, {}),
    "occlude.svg": ("edges", 2.0, {"occlude": True}),  # the line's 2 px band has edges both sides
    "hatch.svg": ("dark", HATCH_M / M_PER_PX / 2 * K, {"hatch_m": HATCH_M}),
}


@pytest.fixture(scope="module")
def shots(chromium_exe: str, tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    tmp = tmp_path_factory.mktemp("corpus")
    files = []
    for f in sorted(CORPUS.glob("*.svg")):
        files.append(tmp / f.name)
        files[-1].write_text(f.read_text())
    # controls: the same files without the feature under test
    clip = (CORPUS / "clip_rect.svg").read_text().replace(' clip-path="url(#c)"', "")
    (tmp / "ctl_unclipped.svg").write_text(clip)
    frame = (CORPUS / "image_silhouette.svg").read_text()
    (tmp / "ctl_noframe.svg").write_text(frame.replace('stroke-width="3"', 'stroke-width="0"'))
    files += [tmp / "ctl_unclipped.svg", tmp / "ctl_noframe.svg"]
    return screenshots(chromium_exe, files, SIZE)


def _ours(name: str, **kw: object) -> list[np.ndarray]:
    return read_svg_polylines(CORPUS / name, DRAWABLE, CFG.drawing.curve_tolerance_m, [], **kw)


def _agree(m: dict[str, float]) -> bool:
    return (m["ours_to_browser"] <= TOL and m["browser_to_ours"] <= TOL and m["extent"] <= TOL
            and m["ours_max"] <= 3 * TOL and m["browser_max"] <= 3 * TOL)  # fmt: skip


@pytest.mark.parametrize("name", sorted(CASES))
def test_strokes_match_the_browser_within_the_ink_width(shots, name: str) -> None:
    mode, reach, kw = CASES[name]
    browser = browser_pixels(shots[name], mode)
    m = mismatch(browser, ours_pixels(_ours(name, **kw), browser.shape), reach)
    assert _agree(m), f"{name}: {m} (tolerance {TOL:.2f} px)"


def test_the_comparison_fails_without_the_feature(shots) -> None:
    """Unclipped lines against the clipped picture, and occlude off, are caught."""
    clipped = _ours("clip_rect.svg")
    unclipped = browser_pixels(shots["ctl_unclipped.svg"], "dark")  # the browser, no clip-path
    assert not _agree(mismatch(unclipped, ours_pixels(clipped, unclipped.shape), K))
    e = browser_pixels(shots["occlude.svg"], "edges")
    assert not _agree(mismatch(e, ours_pixels(_ours("occlude.svg"), e.shape), 2.0))


def test_an_image_of_a_silhouette_is_drawn_by_its_outline_without_the_frame(
    shots, tmp_path: Path
) -> None:
    """The browser's picture of image_silhouette.svg, saved as a PNG and read as an image: the
    outline (with the eyes) matches the picture's edges without the frame."""
    from magnasketch.drawing import load_drawing_notes
    from magnasketch.drawing.raster import ink_mask, load_grey
    from magnasketch.drawing.regions import RegionOptions, image_lines

    png = tmp_path / "silhouette.png"
    Image.fromarray(shots["image_silhouette.svg"]).save(png)
    ink = ink_mask(load_grey(png), -1, False, "png")
    m_px = min(DRAWABLE[0] / ink.shape[1], DRAWABLE[1] / ink.shape[0])
    notes: list[str] = []
    opts = RegionOptions(fill_width_px=CFG.drawing.image_fill_width_m / m_px)
    lines = [ln / K for ln in image_lines(ink, opts, notes)]
    assert any("1 filled region" in n for n in notes) and any("border" in n for n in notes)
    assert len(lines) == 3  # the outline and the two eyes
    target = browser_pixels(shots["ctl_noframe.svg"], "edges")
    assert _agree(mismatch(target, ours_pixels(lines, target.shape), 1.0))
    _, cli_notes = load_drawing_notes(str(png), CFG)
    assert cli_notes == notes
