"""The foundation commands as a user runs them, including bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "magnasketch", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_help_and_version() -> None:
    out = run("--help")
    assert out.returncode == 0
    for cmd in ("config", "model", "optimize", "bench"):
        assert cmd in out.stdout
    v = run("--version")
    assert v.returncode == 0 and v.stdout.startswith("magnasketch ")


def test_config_show_lists_units_and_loads_back(tmp_path) -> None:
    from magnasketch.config import load_config, preset

    out = run("config", "show", "--preset", "paper")
    assert out.returncode == 0
    assert "airframe_mass_kg = 0.033885  # [kg]" in out.stdout
    assert "beyond what a Crazyflie can produce" in out.stderr
    f = tmp_path / "shown.toml"
    f.write_text(out.stdout)
    assert load_config(toml_path=f) == preset("paper")


def test_model_check_reports_stable_equilibria() -> None:
    out = run("model", "check")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "stable" in out.stdout and "UNSTABLE" not in out.stdout
    assert "residual" in out.stdout


def test_optimize_writes_trajectory(tmp_path, paper_dir) -> None:
    from magnasketch.trajectory import read_trajectory

    out = tmp_path / "traj.csv"
    res = run("optimize", str(paper_dir / "waypoints" / "circle_FD.csv"), "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert "position error" in res.stdout and "QP solve per step" in res.stdout
    traj = read_trajectory(out)
    assert len(traj) == 1000


def _bad_inputs(tmp_path: Path) -> dict[str, tuple[list[str], str]]:
    cols = tmp_path / "cols.csv"
    cols.write_text("a,b,c\n1,2,3\n")
    nan = tmp_path / "nan.csv"
    nan.write_text(
        "x,y,z,u,v,w,phi,theta,psi,p,q,r\n"
        + "0,0,0,0,0,0,0,0,0,0,0,0\n"
        + "nan,0,0,0,0,0,0,0,0,0,0,0\n"
    )
    inf = tmp_path / "inf.csv"
    inf.write_text(
        "x,y,z,u,v,w,phi,theta,psi,p,q,r\n"
        + "0,0,0,0,0,0,0,0,0,0,0,0\n"
        + "inf,0,0,0,0,0,0,0,0,0,0,0\n"
    )
    empty = tmp_path / "empty.csv"
    empty.write_text("x,y,z,u,v,w,phi,theta,psi,p,q,r\n")
    good = tmp_path / "good.csv"
    good.write_text("x,y,z,u,v,w,phi,theta,psi,p,q,r\n" + "0,0,0,0,0,0,0,0,0,0,0,0\n" * 3)
    toml = tmp_path / "bad.toml"
    toml.write_text("[model]\nmagnet_pull_N = 'strong'\n")
    return {
        "missing": ([str(tmp_path / "nope.csv")], "not found"),
        "columns": ([str(cols)], "unrecognised columns"),
        "nan": ([str(nan)], "NaN or infinite"),
        "inf": ([str(inf)], "NaN or infinite"),
        "empty": ([str(empty)], "no rows"),
        "preset": ([str(good), "--preset", "nope"], "unknown preset"),
        "toml": ([str(good), "--config", str(toml)], "must be a number"),
    }


@pytest.mark.parametrize("case", ["missing", "columns", "nan", "inf", "empty", "preset", "toml"])
def test_optimize_bad_input_is_one_line_exit_2(tmp_path, case: str) -> None:
    args, message = _bad_inputs(tmp_path)[case]
    out_file = tmp_path / "out.csv"
    res = run("optimize", *args, "-o", str(out_file))
    assert res.returncode == 2
    err = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and message in err[0], res.stderr
    assert "Traceback" not in res.stderr
    assert not out_file.exists()
