"""The fill policy's options, the complexity reduction and the image rules, without a browser:
hatching, hidden lines, duplicates, detail under the ink width, filled regions, border lines,
and their refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageDraw

from magnasketch.drawing import load_drawing_notes
from magnasketch.drawing.geometry import total_length
from magnasketch.errors import UserError

from .helpers import CFG, svg, write

NATIVE = {"fit": "none", "merge_tolerance_m": 0.0}  # 1 user unit = 1 mm with svg()


def _load(tmp_path: Path, body: str, **kw):  # noqa: ANN202
    return load_drawing_notes(str(write(tmp_path / "t.svg", svg(body))), CFG, **NATIVE, **kw)


def test_hatching_fills_a_square_at_the_spacing_and_angle(tmp_path: Path) -> None:
    d, notes = _load(tmp_path, '<rect x="10" y="12" width="40" height="40"/>', hatch_m=0.005,
                     hatch_angle_deg=0.0)  # fmt: skip
    (zig,) = [s for s in d.strokes if len(s) == 16]  # 8 lines joined into one zig-zag
    flat = [zig[i : i + 2] for i in range(0, 16, 2)]
    ys = np.sort([s[0, 1] for s in flat])
    assert all(np.ptp(s[:, 1]) < 1e-9 for s in flat)  # y = 15, 20, ... 50 mm on the page grid
    assert np.diff(ys) == pytest.approx([0.005] * 7, abs=1e-6)
    assert total_length(flat) == pytest.approx(8 * 0.040, rel=1e-6)
    assert total_length([zig]) == pytest.approx(8 * 0.040 + 7 * 0.005, rel=1e-6)
    assert any("hatched every 5 mm at 0 deg" in n for n in notes)
    d45, _ = _load(tmp_path, '<rect x="10" y="12" width="40" height="40"/>', hatch_m=0.005)
    seg = np.concatenate([np.diff(s, axis=0) for s in d45.strokes])
    slanted = seg[(np.abs(seg) > 1e-6).all(axis=1) & (np.hypot(*seg.T) > 0.016)]  # hatch lines
    assert len(slanted) >= 5 and np.allclose(slanted[:, 1] / slanted[:, 0], 1.0)  # 45 deg ccw


def test_occlude_hides_what_a_later_fill_covers(tmp_path: Path) -> None:
    body = ('<line x1="0" y1="50" x2="100" y2="50" stroke="black"/>'
            '<rect x="40" y="20" width="20" height="60" fill="red"/>')  # fmt: skip
    plain, _ = _load(tmp_path, body)
    hidden, notes = _load(tmp_path, body, occlude=True)
    # the line loses the 20 mm under the square (the square's outline is drawn either way,
    # less a stroke width where the line crosses it)
    assert total_length(plain.strokes) - total_length(hidden.strokes) == pytest.approx(0.020, abs=5e-4)
    assert len(hidden.strokes) == len(plain.strokes) + 1
    assert any("1 element(s) partly or wholly hidden" in n for n in notes)


def test_a_duplicate_path_is_drawn_once_and_tiny_detail_becomes_a_dot(tmp_path: Path) -> None:
    body = ('<path d="M10 10 H90 V60" fill="none" stroke="black"/>'
            '<path d="M10 10 H90 V60" fill="none" stroke="black"/>'
            '<path d="M20 10.2 H70" fill="none" stroke="black"/>'  # along the first one
            '<path d="M20 80 h0.3 v0.3" fill="none" stroke="black"/>'  # under the ink width
            '<path d="M90.2 40 l0.2 0.2" fill="none" stroke="black"/>')  # on the first line
    d, notes = _load(tmp_path, body)
    assert total_length(d.strokes) == pytest.approx(0.130, abs=0.002)
    (note,) = [n for n in notes if n.startswith("simplified")]
    assert "2 piece(s) that overlap" in note and "2 stroke(s) smaller than the 1 mm" in note
    assert "1 drawn as dots, 1 under other lines" in note
    merged, _ = load_drawing_notes(str(tmp_path / "t.svg"), CFG, fit="none")  # default merging
    assert total_length(merged.strokes) == pytest.approx(0.130, abs=0.002)
    kept, notes = _load(tmp_path, body, dedupe=False)
    assert total_length(kept.strokes) == pytest.approx(0.130 * 2 + 0.050 + 0.0006 + 0.00028, abs=0.002)
    assert not any(n.startswith("simplified") for n in notes)


def test_crossing_lines_are_not_simplified(tmp_path: Path) -> None:
    body = '<path d="M0 50 H100 M50 0 V100 M0 0 L100 100" fill="none" stroke="black"/>'
    d, notes = _load(tmp_path, body)
    assert total_length(d.strokes) == pytest.approx(0.200 + 0.1 * np.sqrt(2), rel=1e-6)
    assert not any(n.startswith("simplified") for n in notes)


def _silhouette(path: Path, frame: bool = False) -> Path:
    im = Image.new("L", (300, 300), 255)
    d = ImageDraw.Draw(im)
    d.ellipse([60, 120, 240, 290], fill=0)
    d.ellipse([90, 40, 210, 160], fill=0)
    d.ellipse([115, 80, 135, 100], fill=255)  # eyes
    d.ellipse([165, 80, 185, 100], fill=255)
    d.line([(20, 60), (70, 20)], fill=0, width=6)  # line art beside it
    if frame:
        d.rectangle([0, 0, 299, 299], outline=0, width=4)
        d.line([(296, 0), (296, 299)], fill=0, width=3)
    im.save(path)
    return path


def test_a_filled_silhouette_is_drawn_by_its_outline_and_line_art_by_its_skeleton(
    tmp_path: Path,
) -> None:
    img = _silhouette(tmp_path / "cat.png")
    d, notes = load_drawing_notes(str(img), CFG)
    assert len(d.strokes) == 4  # the outline, two eyes, the line
    assert any("1 filled region(s)" in n and "outline" in n for n in notes)
    closed = [s for s in d.strokes if np.allclose(s[0], s[-1], atol=1e-3)]
    assert len(closed) == 3
    skel, notes = load_drawing_notes(str(img), CFG, image_regions=False)
    assert not any("filled region" in n for n in notes)
    assert len(skel.strokes) != 4
    hatched, _ = load_drawing_notes(str(img), CFG, hatch_m=0.005)
    assert hatched.summary()["pen_down_m"] > 3 * d.summary()["pen_down_m"]
    assert len(hatched.strokes) < 30  # hatch lines joined into zig-zags


def test_a_page_frame_at_the_border_is_dropped_unless_kept(tmp_path: Path) -> None:
    img = _silhouette(tmp_path / "framed.png", frame=True)
    d, notes = load_drawing_notes(str(img), CFG)
    assert len(d.strokes) == 4
    assert any("dropped 1 long straight line(s) touching the image border" in n for n in notes)
    kept, notes = load_drawing_notes(str(img), CFG, drop_border_lines=False)
    assert len(kept.strokes) > 4 and not any("border" in n for n in notes)
    only = tmp_path / "only_frame.png"
    im = Image.new("L", (200, 100), 255)
    ImageDraw.Draw(im).rectangle([0, 0, 199, 99], outline=0, width=3)
    im.save(only)
    with pytest.raises(UserError, match="frame or ruler lines.*--keep-border-lines"):
        load_drawing_notes(str(only), CFG)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--hatch", "0.05mm"], "hatch spacing 0.05 mm is finer than 0.2 mm"),
        (["--hatch", "wide"], "--hatch 'wide' is not a length"),
        (["--fill-width", "-3mm"], "image_fill_width_m must be a non-negative"),
    ],
)
def test_bad_fill_options_are_one_line_errors(
    tmp_path: Path, monkeypatch, capsys, args: list[str], words: str
) -> None:
    from .test_strokes_cli import run

    p = write(tmp_path / "a.svg", svg('<rect x="1" y="1" width="5" height="5"/>'))
    code, out, err = run(monkeypatch, capsys, str(p), "-o", str(tmp_path / "s.svg"), *args)
    assert code == 2, err
    assert words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s.svg").exists()


def test_the_options_reach_strokes_and_draw(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from magnasketch.cli import app

    for cmd in ("strokes", "draw", "plan"):
        r = CliRunner().invoke(app, [cmd, "--help"], env={"COLUMNS": "200"})
        for opt in ("--hatch", "--occlude", "--keep-detail", "--no-fill-regions",
                    "--keep-border-lines", "--fill-width", "--hatch-angle"):  # fmt: skip
            assert opt in r.output, (cmd, opt)
    p = write(tmp_path / "a.svg", svg('<rect x="10" y="10" width="40" height="40"/>'))
    r = CliRunner().invoke(app, ["strokes", str(p), "-o", str(tmp_path / "s.svg"), "--hatch",
                                 "5mm", "--json"])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "hatched every 5 mm" in r.output


def test_content_outside_the_viewport_or_clip_is_refused_or_named(tmp_path: Path) -> None:
    outside = svg('<circle cx="300" cy="300" r="20" fill="none" stroke="black"/>')
    with pytest.raises(UserError, match=r"nothing drawable \(its 1 element\(s\) lie outside"):
        load_drawing_notes(str(write(tmp_path / "o.svg", outside)), CFG)
    dangling = svg('<rect x="10" y="10" width="20" height="20" clip-path="url(#nope)"/>')
    d, notes = load_drawing_notes(str(write(tmp_path / "d.svg", dangling)), CFG, **NATIVE)
    assert total_length(d.strokes) == pytest.approx(0.080, rel=1e-6)
    assert any("1 clip-path reference(s) to no <clipPath>: drawn unclipped" in n for n in notes)
