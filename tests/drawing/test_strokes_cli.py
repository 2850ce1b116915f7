"""`magnasketch strokes`: outputs, --json, options, and bad input as one line with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from magnasketch.cli import main
from magnasketch.drawing import read_strokes_svg

from .helpers import svg, write

EXE = Path(sys.executable).parent / "magnasketch"


def run(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["magnasketch", "strokes", *args])
    try:
        main()
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_json_stats_svg_and_preview(tmp_path: Path, monkeypatch, capsys) -> None:
    out, png = tmp_path / "s.svg", tmp_path / "p.png"
    code, stdout, err = run(
        monkeypatch,
        capsys,
        "text:Hi",
        "-o",
        str(out),
        "--preview",
        str(png),
        "--board",
        "300x200mm",
        "--margin",
        "10mm",
        "--start",
        "-0.14,-0.09",
        "--json",
    )
    assert code == 0, err
    stats = json.loads(stdout)
    assert set(stats) >= {"strokes", "pen_down_m", "pen_up_m", "lifts", "bbox_m"}
    d = read_strokes_svg(out)
    assert stats["strokes"] == len(d.strokes) and d.board_size_m == (0.3, 0.2)
    x0, y0, x1, y1 = stats["bbox_m"]
    assert max((x1 - x0) / 0.28, (y1 - y0) / 0.18) == pytest.approx(1.0)  # fills the margin box
    assert x0 >= -0.14 - 1e-9 and y0 >= -0.09 - 1e-9
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_notes_go_to_stderr_and_summary_to_stdout(tmp_path: Path, monkeypatch, capsys) -> None:
    code, stdout, err = run(monkeypatch, capsys, "shape:figure8", "-o", str(tmp_path / "f.svg"))
    assert code == 0 and "1 strokes" in stdout and "note:" in err and "scaled" in err


BAD = {
    "truncated.svg": svg('<line x1="0" y1="0" x2="10" y2="10"/>')[:-25],
    "empty.svg": svg(""),
    "bomb.svg": '<!DOCTYPE svg [<!ENTITY a "aa">]><svg xmlns="http://www.w3.org/2000/svg">&a;</svg>',
    "blank.png": None,
    "fake.png": "not an image",
    "data.xyz": "1 2 3",
}


@pytest.mark.parametrize("name", [*BAD, "shape:nope", "text:\u65e5\u672c", "missing.svg"])
def test_bad_input_one_line_exit_2_no_output(tmp_path: Path, monkeypatch, capsys, name) -> None:
    if name in BAD:
        p = tmp_path / name
        if BAD[name] is None:
            from PIL import Image

            Image.new("L", (20, 20), 255).save(p)
        else:
            write(p, BAD[name])
        arg = str(p)
    else:
        arg = name if ":" in name else str(tmp_path / name)
    out = tmp_path / "out.svg"
    code, stdout, err = run(
        monkeypatch, capsys, arg, "-o", str(out), "--preview", str(tmp_path / "p.png")
    )
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists() and not (tmp_path / "p.png").exists()


def test_bad_option_values(tmp_path: Path, monkeypatch, capsys) -> None:
    for args in (
        ["--board", "big"],
        ["--margin", "lots"],
        ["--start", "1"],
        ["--fit", "cover"],
        ["--order", "random"],
        ["--skeleton", "magic"],
        ["--text-mode", "ocr"],
    ):
        code, _, err = run(monkeypatch, capsys, "text:Hi", "-o", str(tmp_path / "o.svg"), *args)
        assert code == 2 and err.startswith("error: "), args


def test_console_script_help_is_fast_and_lists_inputs() -> None:
    r = subprocess.run([str(EXE), "strokes", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "shape:NAME" in r.stdout
