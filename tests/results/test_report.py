"""report.html: sections for what is given, self-contained, written atomically."""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from magnasketch.errors import UserError
from magnasketch.results.report import write_report

from . import synth


class Scan(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.sections: list[str] = []
        self.srcs: list[str] = []
        self.iframes: list[dict] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        a = dict(attrs)
        if tag == "section":
            self.sections.append(a["id"])
        if tag in ("img", "script", "link") and (a.get("src") or a.get("href")):
            self.srcs.append(a.get("src") or a.get("href"))
        if tag == "iframe":
            self.iframes.append(a)


def scan(path: Path) -> Scan:
    s = Scan()
    s.feed(path.read_text(encoding="utf-8"))
    return s


def full_report(tmp_path: Path) -> Path:
    log = synth.synthetic_log(tmp_path)
    ref, traj = synth.synthetic_reference_and_trajectory()
    Image.fromarray(np.full((30, 40, 3), 230, np.uint8)).save(tmp_path / "ink.png")
    return write_report(
        tmp_path / "out",
        drawing=synth.drawing(),
        reference=ref,
        trajectory=traj,
        log=log,
        metrics={"coverage": 0.93, "nested": {"a": 1}},
        ink_png=tmp_path / "ink.png",
        hover_u=0.55,
        u_bounds=(0.0, 1.0),
        title="Circle <test>",
    )


def test_full_report_has_every_section_and_no_external_resource(tmp_path: Path) -> None:
    path = full_report(tmp_path)
    s = scan(path)
    assert s.sections == ["metrics", "flight", "replay", "trajectory", "drawing"]
    assert len(s.srcs) == 13 and all(src.startswith("data:image/png;base64,") for src in s.srcs)
    assert len(s.iframes) == 1 and "MeshCat.Viewer" in s.iframes[0]["srcdoc"]
    assert (path.parent / "replay.html").is_file()
    text = path.read_text(encoding="utf-8")
    assert "Circle &lt;test&gt;" in text and "<td>nested</td><td>a 1</td>" in text
    assert "93.0 %" in text
    # the log's drawing-phase error is in the body table (est lags sp by 0.2 s on r = 8 cm), mm
    m = re.search(r"Mean \|x error\| at each instant \(estimate vs setpoint\)</td><td>([0-9.]+) mm", text)
    assert m and 5 < float(m.group(1)) < 20
    assert text.count("<figcaption>") == 13
    assert not list(path.parent.glob(".*.tmp"))


def test_sections_only_for_what_is_given(tmp_path: Path) -> None:
    path = write_report(tmp_path, drawing=synth.drawing())
    assert scan(path).sections == ["drawing"]
    assert not (tmp_path / "replay.html").exists()
    ref, _ = synth.synthetic_reference_and_trajectory()
    assert scan(write_report(tmp_path / "r", reference=ref)).sections == ["reference"]
    assert scan(write_report(tmp_path / "m", metrics={"x": 1})).sections == ["metrics"]


def test_failed_report_leaves_the_previous_one(tmp_path: Path) -> None:
    path = write_report(tmp_path, metrics={"x": 1.0})
    before = path.read_text(encoding="utf-8")
    with pytest.raises(UserError, match="not found"):
        write_report(tmp_path, metrics={"x": 2.0}, ink_png=tmp_path / "missing.png")
    assert path.read_text(encoding="utf-8") == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


def test_cli_report_and_replay_from_stage_files(tmp_path: Path) -> None:
    import json

    from typer.testing import CliRunner

    from magnasketch.cli import app

    log = synth.write_synthetic_log(tmp_path / "log.csv")
    (tmp_path / "metrics.json").write_text(json.dumps({"coverage": 0.5}))
    r = CliRunner().invoke(
        app,
        ["report", "-o", str(tmp_path / "out"), "--log", str(log), "--metrics",
         str(tmp_path / "metrics.json"), "--title", "cli"],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    s = scan(tmp_path / "out" / "report.html")
    assert s.sections == ["metrics", "flight", "replay"]
    r = CliRunner().invoke(app, ["replay", str(log), "-o", str(tmp_path / "r.html")])
    assert r.exit_code == 0, r.output
    assert "MeshCat.Viewer" in (tmp_path / "r.html").read_text(encoding="utf-8")


def test_control_effort_uses_the_models_hover_and_bounds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import magnasketch.results.plots as plots
    from magnasketch.config import load_config
    from magnasketch.model.equilibrium import hover

    m = load_config("cf21").model
    _, traj = synth.synthetic_reference_and_trajectory()
    seen: dict = {}
    orig = plots.trajectory_figures

    def spy(*a, **kw):
        seen.update(kw)
        return orig(*a, **kw)

    monkeypatch.setattr(plots, "trajectory_figures", spy)
    write_report(tmp_path, trajectory=traj, model=m)
    assert seen["hover_u"] == pytest.approx(hover(m, z=0.3)[1][0])
    assert seen["bounds"] == (m.u_min, m.u_max)


def test_a_log_without_estimates_still_gives_a_report(tmp_path: Path) -> None:
    """A crashed flight: the report says why there are no errors instead of failing."""
    from magnasketch.flightlog import read_flight_log

    p = synth.write_synthetic_log(tmp_path / "log.csv")
    lines = p.read_text().splitlines()
    cols = lines[0].split(",")
    out = [lines[0]]
    for ln in lines[1:]:
        parts = ln.split(",")
        for c in ("est_x", "est_y", "est_z"):
            parts[cols.index(c)] = ""
        out.append(",".join(parts))
    p.write_text("\n".join(out) + "\n")
    path = write_report(tmp_path / "out", log=read_flight_log(p), metrics={"status": "crashed"})
    s = scan(path)
    assert s.sections[:2] == ["notes", "metrics"] and "replay" in s.sections
    assert "cannot be scored" in path.read_text(encoding="utf-8")


METRICS = {
    "status": "ok",
    "temporal_error_mean_m": {"x": 0.0015, "y": 0.0012, "z": 0.0027},
    "max_tilt_deg": 2.8,
    "min_motor": 0.25,
    "max_motor": 1.0,
    "flight_s": 24.3,
    "spatial_error_mean_m": 0.0005,
    "spatial_error_p95_m": 0.002,
    "coverage": 0.997,
    "stray_ink_m": 0.05,
    "ink_length_m": 1.0,
    "aligned_spatial_error_mean_m": 0.0004,
    "aligned_coverage": 1.0,
    "placement_offset_m": {"x": -0.0005, "y": 0.0003},
    "placement_yaw_deg": -0.1,
    "new_key": 3.5,
}


def test_report_states_a_verdict_warnings_and_labelled_numbers(tmp_path: Path) -> None:
    """On a constructed metrics set: the verdict, the saturation warning, what was not drawn,
    every figure with a human label in its one unit, ink against strokes before the body's."""
    path = write_report(
        tmp_path, metrics=METRICS, u_bounds=(0.0, 1.0),
        drawing_notes=["1 embedded <image>"],
    )  # fmt: skip
    text = path.read_text(encoding="utf-8")
    verdict = re.search(r'<p class="verdict">([^<]+)</p>', text)
    assert verdict and verdict.group(1) == (
        "Drew 99.7 % of the strokes, 0.5 mm from them on average (95 % of the ink within 2.0 mm), "
        "in 24 s."
    )
    warnings = re.findall(r'<p class="warning">([^<]+)</p>', text)
    assert any("Motors saturated" in w and "1" in w for w in warnings)
    assert any("Not drawn from the input: 1 embedded &lt;image&gt;" in w for w in warnings)
    rows = dict(re.findall(r"<tr><td>([^<]+)</td><td>([^<]+)</td></tr>", text))
    assert rows["Ink distance from the strokes, mean"] == "0.50 mm"
    assert rows["Stray ink (off the strokes)"] == "50.0 mm (5.0 % of the ink)"
    assert rows["Coverage after alignment"] == "100.0 %"
    assert rows["Placement offset of the ink (x, y)"] == "-0.50 mm, +0.30 mm"
    assert rows["Mean |z error| at each instant (estimate vs setpoint)"] == "2.70 mm"
    assert rows["Flight time (take-off to landing)"] == "24.3 s"
    assert rows["new_key"] == "3.5"  # unknown keys kept under their raw name, once
    # no raw key of a known metric is shown, and no cm anywhere
    assert "spatial_error_mean_m" not in text and " cm<" not in text
    assert text.index("Ink against the strokes") < text.index("Body against its setpoints")


def test_no_warning_for_a_clean_run(tmp_path: Path) -> None:
    clean = {**METRICS, "max_motor": 0.9}
    text = write_report(tmp_path, metrics=clean, u_bounds=(0.0, 1.0)).read_text(encoding="utf-8")
    assert '<p class="warning">' not in text and '<p class="verdict">' in text
