"""`magnasketch plan` end to end: outputs, the paper's files, and one-line errors for bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.drawing import Drawing
from magnasketch.errors import UserError
from magnasketch.planning import plan
from magnasketch.reference import read_reference

from .helpers import strokes_in_order

EXE = Path(sys.executable).parent / "magnasketch"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(EXE), "plan", *args], capture_output=True, text=True, timeout=120)


def _write_reference_csv(path: Path, rows: str) -> Path:
    path.write_text("t,x,y,z,vx,vy,vz,ax,ay,az,yaw,pen\n" + rows)
    return path


def test_plan_shape_writes_reference_summary_and_plot(tmp_path: Path) -> None:
    out, png = tmp_path / "ref.csv", tmp_path / "speed.png"
    r = run("shape:circle", "-o", str(out), "--speed", "0.08", "--accel", "0.4", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    for word in ("drawing time", "pen-down time", "pen-up time", "lifts", "max speed", "max acc"):
        assert word in r.stdout
    ref = read_reference(out)
    assert np.linalg.norm(ref.vel[ref.pen > 0.5], axis=1).max() <= 0.08 * (1 + 1e-6)
    assert np.linalg.norm(ref.acc, axis=1).max() <= 0.4 * (1 + 1e-6)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_paper_waypoints_kept_unchanged_or_retimed(tmp_path: Path, paper_dir: Path) -> None:
    src = paper_dir / "waypoints" / "f8_FD_newstart.csv"
    original = np.loadtxt(src, delimiter=",", skiprows=1)
    out = tmp_path / "kept.csv"
    r = run(str(src), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "slower than its positions" in r.stderr  # the paper's velocity columns are 10x off
    kept = read_reference(out)
    assert len(kept) == len(original) and np.allclose(kept.pos, original[:, :3])
    paper_out = tmp_path / "paper.csv"
    assert run(str(src), "-o", str(paper_out), "--format", "paper").returncode == 0
    assert np.allclose(np.loadtxt(paper_out, delimiter=",", skiprows=1), original)
    retimed = tmp_path / "retimed.csv"
    r = run(str(src), "-o", str(retimed), "--retime", "--no-board-check", "--smooth", "0")
    assert r.returncode == 0, r.stderr
    ref = read_reference(retimed)
    drawing = Drawing(strokes=(original[:, :2],))
    assert strokes_in_order(ref, drawing, 0.0005 + 0.1 * 0.01 / 2 + 1e-6)
    assert np.linalg.norm(ref.acc, axis=1).max() <= 0.5 * (1 + 1e-6)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--speed", "0"], "speed_mps must be a positive"),
        (["--accel", "-1"], "accel_mps2 must be a positive"),
        (["--dt", "0.5"], "dt_s must be between"),
        (["--profile", "wobbly"], "unknown speed profile"),
    ],
)
def test_bad_settings_exit_2_without_output(tmp_path: Path, extra: list[str], message: str) -> None:
    out = tmp_path / "ref.csv"
    r = run("shape:circle", "-o", str(out), *extra)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("rows", "header", "message"),
    [
        ("0,0,0,0,0,0,0,0,0,0,0,1\n0.01,nan,0,0,0,0,0,0,0,0,0,1\n", None, "NaN"),
        ("0,0,0\n0.01,0,0\n", "t,x,y\n", "lacks column(s) z, vx"),
        ("0,0,0,1,0\n", "x,y,z,u,v\n", "lacks column(s) w, phi"),
        ("0,0,0,0,0,0,0,0,0,0,0\n", "t,x,y,z,vx,vy,vz,ax,ay,az,pen\n", "lacks column"),
    ],
)
def test_bad_reference_csv_exit_2(
    tmp_path: Path, rows: str, header: str | None, message: str
) -> None:
    src = tmp_path / "in.csv"
    if header is None:
        _write_reference_csv(src, rows)
    else:
        src.write_text(header + rows)
    out = tmp_path / "out.csv"
    out.write_text("keep me")
    r = run(str(src), "-o", str(out))
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
    assert out.read_text() == "keep me"


def test_strokes_outside_board_and_empty_drawing(tmp_path: Path, paper_dir: Path) -> None:
    src = paper_dir / "waypoints" / "circle_FD.csv"  # radius 0.45 m: larger than the board
    r = run(str(src), "-o", str(tmp_path / "o.csv"), "--retime")
    assert r.returncode == 2 and "leaves the board" in r.stderr
    pen_up = _write_reference_csv(
        tmp_path / "up.csv", "0,0,0,0.02,0,0,0,0,0,0,0,0\n0.01,0,0,0.02,0,0,0,0,0,0,0,0\n"
    )
    r = run(str(pen_up), "-o", str(tmp_path / "o.csv"), "--retime")
    assert r.returncode == 2 and "nothing to retime" in r.stderr
    assert not (tmp_path / "o.csv").exists()
    cfg = load_config()
    with pytest.raises(UserError, match="no strokes"):
        plan(Drawing(strokes=()), cfg)
    with pytest.raises(UserError, match="NaN"):
        plan(Drawing(strokes=(np.array([[0.0, 0.0], [np.nan, 0.0]]),)), cfg)
    with pytest.raises(UserError, match="unknown planning setting"):
        plan(Drawing(strokes=(np.zeros((2, 2)),)), cfg, sped_mps=0.1)


def test_paper_comparison_rows(paper_dir: Path) -> None:
    from magnasketch.paper.plans import format_rows, paper_comparison

    rows = paper_comparison(paper_dir / "waypoints", load_config())
    assert {r.shape for r in rows} == {"figure-8", "circle", "cloud"}
    for r in rows:
        if r.what.startswith("paper:"):
            assert r.draw_s == pytest.approx(10.0)
        if r.what.startswith("ours"):
            assert r.max_accel_mps2 <= (1.0 if "1 m/s^2" in r.what else 0.5) * (1 + 1e-6)
    hl = [r for r in rows if r.shape == "figure-8" and r.what.startswith("HL")][0]
    assert hl.draw_s == pytest.approx(1.372 / 0.075, rel=0.01)
    assert "x paper" in format_rows(rows)


def test_output_folder_is_refused(tmp_path: Path) -> None:
    r = run("shape:circle", "-o", str(tmp_path))
    assert r.returncode == 2 and "is a folder" in r.stderr and "Traceback" not in r.stderr


def test_plan_reads_strokes_svg_in_its_order(tmp_path: Path) -> None:
    from magnasketch.drawing import write_strokes_svg

    from .helpers import sample_drawing

    drawing = sample_drawing()
    svg, out = tmp_path / "strokes.svg", tmp_path / "ref.csv"
    write_strokes_svg(drawing, svg)
    r = run(str(svg), "-o", str(out), "--smooth", "0")
    assert r.returncode == 0, r.stderr
    ref = read_reference(out)
    # strokes.svg stores rounded board millimetres: compare with the strokes as read back
    from magnasketch.drawing import read_strokes_svg

    stored = read_strokes_svg(svg)
    assert (
        max(np.abs(a - b).max() for a, b in zip(stored.strokes, drawing.strokes, strict=True))
        < 1e-5
    )
    assert strokes_in_order(ref, stored, 0.0005 + 0.1 * 0.01 / 2 + 1e-6)
    assert "strokes / lifts          4 / 3" in r.stdout
