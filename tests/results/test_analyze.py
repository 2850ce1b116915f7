"""analyze: the paper's per-file numbers, our log format, spatial error, groups and the CLI."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from magnasketch.cli import app
from magnasketch.errors import UserError
from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES, FlightLogWriter
from magnasketch.results.analyze import (
    FileMetrics,
    analyze,
    file_metrics,
    group_metrics,
    parse_group,
)
from magnasketch.results.tracking import (
    distance_to_segments,
    distance_to_segments_brute,
    load_tracked,
    spatial_errors_m,
)

# The README of the paper's flight_logs: per file mean absolute x/y/z error in cm.
PAPER_TABLE = {
    "hl_commander/results_f8.csv": (2.71, 3.08, 0.36),
    "ll_commander/figure8_no_magnet.csv": (4.93, 5.90, 0.81),
    "ll_commander/figure8_magnet.csv": (4.29, 5.72, 0.47),
    "hl_commander/circle_results.csv": (2.54, 2.66, 0.46),
    "ll_commander/circle_no_magnet.csv": (3.05, 3.54, 0.29),
    "ll_commander/circle_magnet.csv": (3.19, 3.55, 0.34),
}


@pytest.mark.parametrize("rel", sorted(PAPER_TABLE))
def test_paper_logs_reproduce_readme_table(paper_dir: Path, rel: str) -> None:
    m = file_metrics(load_tracked(paper_dir / "flight_logs" / rel))
    got = tuple(round(100 * v, 2) for v in (m.mean_abs_x_m, m.mean_abs_y_m, m.mean_abs_z_m))
    assert got == PAPER_TABLE[rel]


@pytest.mark.parametrize("summary", ["f8", "circle"])
def test_paper_logs_reproduce_summary_csvs(paper_dir: Path, summary: str) -> None:
    logs = paper_dir / "flight_logs"
    with open(logs / f"{summary}_average_errors_summary.csv", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3
    for row in rows:
        name = Path(row["File"]).name
        path = next(logs.glob(f"*/{name}"))
        m = file_metrics(load_tracked(path))
        want = [float(row[f"Average {a}_Error"]) for a in "xyz"]
        np.testing.assert_allclose(
            [m.mean_abs_x_m, m.mean_abs_y_m, m.mean_abs_z_m], want, rtol=1e-12
        )


def test_paper_spatial_error_is_mm_not_cm(paper_dir: Path) -> None:
    """README: 7 to 11 mm mean, p95 15 to 35 mm: most of the temporal error is lag."""
    res = analyze([paper_dir / "flight_logs" / rel for rel in sorted(PAPER_TABLE)])
    for f in res.files:
        assert 6.5e-3 < f.spatial_mean_m < 12e-3, f
        assert 14.5e-3 < f.spatial_p_m < 35e-3, f
        assert f.spatial_mean_m < 0.5 * min(f.mean_abs_x_m, f.mean_abs_y_m), f
    # the firmware PID lags the low-level commander by ~0.6 s (rows at 100 Hz)
    ll = [f for f in res.files if "magnet" in f.name]
    assert all(50 <= f.lag_rows <= 70 and f.lag_s is None for f in ll)
    assert all(f.lag_xy_mean_m < 0.4 * np.hypot(f.mean_abs_x_m, f.mean_abs_y_m) for f in ll)


def test_lag_of_a_timed_log_is_in_seconds(tmp_path: Path) -> None:
    from magnasketch.results.tracking import tracked_from_paper_array

    th = np.linspace(0, 2 * np.pi, 400)
    ref = np.column_stack([0.1 * np.cos(th), 0.1 * np.sin(th), np.zeros_like(th)])
    est = np.roll(ref, 12, axis=0)
    est[:12] = ref[0]
    m = file_metrics(tracked_from_paper_array(np.column_stack([est, est - ref])))
    assert m.lag_rows == 12 and m.lag_xy_mean_m < 1e-12
    tp = load_tracked(write_log(tmp_path / "log.csv"))
    assert file_metrics(tp).lag_s == pytest.approx(0.01 * file_metrics(tp).lag_rows)


def test_group_sd_is_sample_sd_like_the_paper() -> None:
    """Paper HL row: 2.79 +- 0.30 cm in x over figure-8 (2.71), circle (2.54) and cloud (3.12)."""
    files = [
        FileMetrics(f"f{i}", "paper", 10, x / 100, 0.0, 0.0, 0.0, 0.0, 0.0)
        for i, x in enumerate((2.71, 2.54, 3.12))
    ]
    g = group_metrics("HL", files)
    assert round(100 * g.mean_xyz_m[0], 2) == 2.79
    assert round(100 * g.sd_xyz_m[0], 2) == 0.30
    assert group_metrics("one", files[:1]).sd_xyz_m == (0.0, 0.0, 0.0)


def _row(t: float, mode: str, sp: tuple[float, float, float], est: tuple[float, ...]) -> list:
    row = [float("nan")] * len(FLIGHTLOG_HEADER)
    row[0], row[1] = t, MODES.index(mode)
    row[2:5] = sp
    row[5:8] = (0.0, 0.0, 0.0)
    row[8:11] = est
    return row


def write_log(path: Path, offset=(0.004, -0.002, 0.001)) -> Path:
    """Two 10 cm strokes along x (y = 0 and y = 0.05) with a lift in between; takeoff far off."""
    with FlightLogWriter(path) as w:
        t = 0.0
        for _ in range(20):
            w.write(_row(t, "takeoff", (0.0, 0.0, 0.3), (0.2, 0.2, 0.1)))
            t += 0.01
        for y0 in (0.0, 0.05):
            for x in np.linspace(0.0, 0.1, 51):
                sp = (float(x), y0, 0.0)
                est = tuple(s + o for s, o in zip(sp, offset, strict=True))
                w.write(_row(t, "draw", sp, est))
                t += 0.01
            if y0 == 0.0:
                for _ in range(10):  # lift: far from both strokes, must not count
                    w.write(_row(t, "lift", (0.1, 0.025, 0.02), (0.3, 0.3, 0.3)))
                    t += 0.01
    return path


def test_our_log_scores_draw_rows_only(tmp_path: Path) -> None:
    tp = load_tracked(write_log(tmp_path / "log.csv"))
    assert tp.selection == "draw rows" and len(tp) == 102 and tp.fmt == "magnasketch"
    assert len(tp.runs()) == 2  # the lift splits the commanded path
    m = file_metrics(tp)
    np.testing.assert_allclose([m.mean_abs_x_m, m.mean_abs_y_m, m.mean_abs_z_m], [4e-3, 2e-3, 1e-3])
    # spatial: the 4 mm along-track offset is lag, not error, except past the stroke ends: of
    # each stroke's 51 rows (x = 0, 2, ..., 100 mm) 49 lie 2 mm beside it, the last two 2 and
    # 4 mm past its end
    d = spatial_errors_m(tp)
    assert np.median(d) == pytest.approx(2e-3, abs=1e-9)
    past = np.hypot([2e-3, 4e-3], 2e-3)
    assert m.spatial_mean_m == pytest.approx((49 * 2e-3 + past.sum()) / 51, rel=1e-9)
    assert m.spatial_p_m == pytest.approx(2e-3, rel=1e-9)  # 4 of 102 rows lie farther
    assert m.spatial_max_m == pytest.approx(past[1], rel=1e-9)


def test_spatial_error_ignores_the_jump_between_strokes(tmp_path: Path) -> None:
    """A point on the straight line joining two strokes is far from both strokes."""
    p = tmp_path / "log.csv"
    with FlightLogWriter(p) as w:
        w.write(_row(0.00, "draw", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        w.write(_row(0.01, "draw", (0.01, 0.0, 0.0), (0.01, 0.0, 0.0)))
        w.write(_row(0.02, "lift", (0.05, 0.0, 0.02), (0.05, 0.0, 0.02)))
        w.write(_row(0.03, "draw", (0.10, 0.0, 0.0), (0.05, 0.0, 0.0)))
        w.write(_row(0.04, "draw", (0.11, 0.0, 0.0), (0.11, 0.0, 0.0)))
    d = spatial_errors_m(load_tracked(p))
    assert d[2] == pytest.approx(0.04)


def test_log_without_modes_uses_all_rows(tmp_path: Path) -> None:
    p = tmp_path / "nomode.csv"
    lines = [",".join(FLIGHTLOG_HEADER)]
    for i in range(5):
        r = ["" for _ in FLIGHTLOG_HEADER]
        r[0] = f"{i * 0.01}"
        r[2:5] = [f"{i * 0.01}", "0", "0"]
        r[8:11] = [f"{i * 0.01}", "0.003", "0"]
        lines.append(",".join(r))
    p.write_text("\n".join(lines) + "\n")
    tp = load_tracked(p)
    assert tp.selection == "all rows" and len(tp) == 5
    assert file_metrics(tp).mean_abs_y_m == pytest.approx(0.003)


def test_distance_to_segments_matches_dense_sampling() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(7, 2)), rng.normal(size=(7, 2))
    b[0] = a[0]  # a zero-length segment is a point
    pts = rng.normal(size=(300, 2)) * 2
    s = np.linspace(0, 1, 4001)[:, None, None]
    dense = (a[None] + s * (b - a)[None]).reshape(-1, 2)
    brute = np.sqrt(((pts[:, None] - dense[None]) ** 2).sum(-1)).min(1)
    got = distance_to_segments_brute(pts, a, b)
    assert np.all(got <= brute + 1e-12)
    np.testing.assert_allclose(got, brute, atol=2e-3)


@pytest.mark.parametrize("long_jump", [False, True])
def test_pruned_distance_equals_brute_force(long_jump: bool) -> None:
    """The KD-tree pruned search is exact: same answer as checking every segment."""
    rng = np.random.default_rng(7)
    path = np.cumsum(rng.normal(scale=0.002, size=(3000, 2)), axis=0)
    if long_jump:
        path[1500:] += 0.3  # one long segment in the middle
    a, b = path[:-1], path[1:]
    pts = path[rng.integers(0, len(path), 800)] + rng.normal(scale=0.01, size=(800, 2))
    np.testing.assert_allclose(
        distance_to_segments(pts, a, b), distance_to_segments_brute(pts, a, b), rtol=0, atol=1e-15
    )


def test_bad_inputs_raise_user_errors(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="not found"):
        load_tracked(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(UserError, match="unrecognised columns"):
        load_tracked(bad)
    with pytest.raises(UserError, match="NAME=FILE1"):
        parse_group("nofiles")
    with pytest.raises(UserError, match="no flight logs"):
        analyze([])
    assert parse_group("HL=a.csv, b.csv") == ("HL", [Path("a.csv"), Path("b.csv")])
    for d in ("r1", "r2"):
        write_log((tmp_path / d).mkdir() or tmp_path / d / "log.csv")
    name, files = parse_group(f"runs={tmp_path}/r*/log.csv")
    assert name == "runs" and [f.parent.name for f in files] == ["r1", "r2"]
    with pytest.raises(UserError, match="no file matches"):
        parse_group(f"x={tmp_path}/zz*/log.csv")


def test_cli_table_csv_json(paper_dir: Path, tmp_path: Path) -> None:
    logs = paper_dir / "flight_logs"
    hl = f"HL={logs / 'hl_commander/results_f8.csv'},{logs / 'hl_commander/circle_results.csv'}"
    out = tmp_path / "t.csv"
    r = CliRunner().invoke(app, ["analyze", "--group", hl, "--csv", str(out)])
    assert r.exit_code == 0, r.output
    assert "2.71   3.08   0.36" in r.output and "2.63+-0.12" in r.output
    rows = list(csv.DictReader(out.open()))
    assert [r["kind"] for r in rows] == ["file", "file", "group"]
    assert float(rows[2]["x_cm"]) == pytest.approx((2.711217 + 2.541164) / 2, abs=1e-5)
    r = CliRunner().invoke(app, ["analyze", "--json", str(logs / "ll_commander/circle_magnet.csv")])
    data = json.loads(r.output)
    assert round(100 * data["files"][0]["mean_abs_y_m"], 2) == 3.55 and data["groups"] == []


def test_cli_bad_log_is_one_line_exit_2(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-c", "from magnasketch.cli import main; main()", "analyze", "nope.csv"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "nope.csv not found" in r.stderr


def test_same_file_names_in_different_folders_are_told_apart(tmp_path: Path) -> None:
    a = write_log((tmp_path / "a").mkdir() or tmp_path / "a" / "log.csv")
    b = write_log((tmp_path / "b").mkdir() or tmp_path / "b" / "log.csv", offset=(0.0, 0.0, 0.0))
    res = analyze([a, b, a])
    assert [f.name for f in res.files] == [str(a), str(b)]
    assert res.files[1].mean_abs_x_m == 0.0 and res.groups[0].name == "all"


def test_cli_analysis_report_has_a_section_per_flight(paper_dir: Path, tmp_path: Path) -> None:
    logs = paper_dir / "flight_logs"
    args = [str(logs / "hl_commander/results_f8.csv"), str(write_log(tmp_path / "ours.csv"))]
    r = CliRunner().invoke(app, ["analyze", *args, "--report", str(tmp_path / "rep")])
    assert r.exit_code == 0, r.output
    page = (tmp_path / "rep" / "report.html").read_text(encoding="utf-8")
    assert page.count("<section") == 3 and page.count("data:image/png;base64,") == 6
    assert "2.71" in page and "results_f8.csv" in page and "ours.csv" in page
