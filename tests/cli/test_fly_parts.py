"""``fly OUT/`` on a drawing in parts, as a user runs it: checks, the question, the hints."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from magnasketch.drawing import Drawing, write_strokes_svg
from magnasketch.trajectory import Trajectory, write_trajectory


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "magnasketch", *args], capture_output=True,
                          text=True, timeout=300)  # fmt: skip


def line(x0: float, x1: float) -> Trajectory:
    """A 1 s pen-down line along x at y = 0 (board frame), level."""
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    x = np.zeros((len(t), 13))
    x[:, 0] = np.linspace(x0, x1, len(t))
    x[:, 3] = 1.0
    x[:, 7] = x1 - x0
    return Trajectory(t=t, x=x, acc=np.zeros((len(t), 3)), u=np.full((len(t), 4), 0.5))


def parts_folder(out: Path) -> None:
    """What draw leaves for a two-part drawing: the manifest and each part's files."""
    rows = []
    for k, (a, b) in enumerate(((-0.05, 0.0), (0.0, 0.05)), 1):
        part = out / "parts" / f"part_{k}"
        part.mkdir(parents=True)
        write_trajectory(line(a, b), part / "setpoints.csv")
        write_strokes_svg(Drawing((np.array([[a, 0.0], [b, 0.0]]),)), part / "strokes.svg")
        rows.append({"index": k, "folder": f"part_{k}", "setpoints": "setpoints.csv",
                     "flight_s": 20.0})  # fmt: skip
    write_strokes_svg(Drawing((np.array([[-0.05, 0.0], [0.05, 0.0]]),)), out / "strokes.svg")
    (out / "parts" / "manifest.json").write_text(json.dumps({"version": 1, "parts": rows}))


def test_dry_run_checks_every_part_and_arms_nothing(tmp_path: Path) -> None:
    out = tmp_path / "out"
    parts_folder(out)
    res = run("fly", str(out), "--dry-run")
    assert res.returncode == 0, res.stderr
    assert "2 parts, one battery each" in res.stdout
    assert "part 1:" in res.stdout and "part 2:" in res.stdout
    assert "nothing was armed" in res.stdout and not (out / "parts" / "part_1" / "log.csv").exists()


def test_flying_a_setpoints_file_of_a_folder_in_parts_says_how(tmp_path: Path) -> None:
    out = tmp_path / "out"
    parts_folder(out)
    res = run("fly", str(out / "setpoints.csv"), "-o", str(tmp_path / "run"))
    assert res.returncode == 2
    assert f"fly it with 'magnasketch fly {out}'" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_a_from_part_beyond_the_last_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "out"
    parts_folder(out)
    res = run("fly", str(out), "--from-part", "3", "--yes", "-o", str(tmp_path / "run"))
    assert res.returncode == 2 and "only 2 parts" in res.stderr
