"""`magnasketch draw` and `compare` end to end, as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "magnasketch", *args], capture_output=True, text=True, timeout=600
    )


FILES = ("strokes.svg", "preview.png", "reference.csv", "trajectory.csv", "setpoints.csv", "log.csv", "ink.png",
         "metrics.json", "report.html")  # fmt: skip


def test_draw_small_shape_end_to_end_and_reuse(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = run("draw", "shape:circle:r=0.03", "-o", str(out))
    assert res.returncode == 0, res.stderr
    for name in FILES:
        assert (out / name).is_file(), name
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok"
    # the shape after the best rigid fit (the positioning moves the whole drawing between the
    # board's calibration and the flight); the paper's baseline draws 5-13 mm from its strokes
    assert 0 < m["aligned_spatial_error_mean_m"] < 1.3e-3 and m["aligned_coverage"] > 0.98
    assert m["spatial_error_mean_m"] < 0.01
    assert m["ink_length_m"] > 0.5 * 2 * 3.1416 * 0.03  # a real line was drawn
    assert "report:" in res.stdout and "spatial error" in res.stdout
    assert "the drawing's shape (after the best rigid fit)" in res.stdout
    html = (out / "report.html").read_text()
    assert "<img" in html and "data:image/png;base64" in html
    before = (out / "trajectory.csv").stat().st_mtime_ns
    again = run("draw", "shape:circle:r=0.03", "-o", str(out))
    assert again.returncode == 0, again.stderr
    assert "reused unchanged stages: strokes, plan, optimize, setpoints, fly" in again.stdout
    assert (out / "trajectory.csv").stat().st_mtime_ns == before
    # a changed input is drawn again from its strokes on (the setpoints sent as they are, which
    # only skips the learning flights: [flight] is not part of the strokes stage's key)
    fast = tmp_path / "fast.toml"
    fast.write_text('[flight]\nsetpoints = "trajectory"\n')
    changed = run("draw", "shape:circle:r=0.04", "-c", str(fast), "-o", str(out))
    assert changed.returncode == 0 and "reused" not in changed.stdout, changed.stderr


def test_draw_bad_input_is_one_line(tmp_path: Path) -> None:
    for args, msg in [
        (["shape:nonsense"], "shape"),
        ([str(tmp_path / "missing.svg")], "not found"),
    ]:
        res = run("draw", *args, "-o", str(tmp_path / "o"))
        assert res.returncode == 2, res.stderr
        errs = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
        assert len(errs) == 1 and msg in errs[0].lower(), res.stderr
        assert "Traceback" not in res.stderr


def test_compare_writes_the_papers_table(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    fast = tmp_path / "fast.toml"  # the table's form is tested here, not the learning's result
    fast.write_text("[flight]\ncompensation_iterations = 1\n")
    res = run(
        "compare",
        "shape:circle:r=0.02",
        "--seeds",
        "1",
        "--methods",
        "hl,mpc-magnet,ours",
        "-c",
        str(fast),
        "-o",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    md = (out / "comparison.md").read_text()
    assert "| Method | firmware | X +- SD (cm) | Y +- SD (cm) | Z +- SD (cm) |" in md
    for method in ("hl", "mpc-magnet", "ours"):  # the paper's methods on the firmware it flew
        assert f"| {method} | {'2026.08' if method == 'ours' else '2024.x'} |" in md
    rows = (out / "comparison.csv").read_text().splitlines()
    assert rows[0].startswith("drawing,method,seed,firmware") and len(rows) == 4
    assert (out / "comparison.png").stat().st_size > 1000
