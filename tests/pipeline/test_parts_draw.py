"""``draw`` of a drawing longer than a (tiny, configured) battery: parts, folders, joins, reuse."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from magnasketch.config import load_config
from magnasketch.flightlog import read_flight_log
from magnasketch.pipeline import run_draw

FLIGHT = {"takeoff_height_m": 0.12, "settle_s": 0.2, "hold_s": 0.3, "goto_speed_mps": 0.25,
          "approach_height_m": 0.03, "land_speed_mps": 0.3, "lift_height_m": 0.04,
          "compensation_iterations": 1}  # fmt: skip


def test_draw_in_two_parts_learns_flies_and_scores_each(tmp_path: Path) -> None:
    cfg = load_config("cf21", overrides={"sim": {"battery_sag_Vps": 0.03}, "flight": FLIGHT})
    out = tmp_path / "out"
    said: list[str] = []
    res = run_draw("shape:circle:r=0.035", out, cfg, say=said.append)
    man = json.loads((out / "parts" / "manifest.json").read_text())
    n = len(man["parts"])
    assert n == 2, said
    assert any("2 parts, one per battery" in s for s in said)  # said before anything flew
    assert said.index(next(s for s in said if "parts, one per battery" in s)) < said.index(
        next(s for s in said if s.startswith("part 1 of 2: flying"))
    )
    for k in (1, 2):
        part = out / "parts" / f"part_{k}"
        for name in ("strokes.svg", "reference.csv", "trajectory.csv", "setpoints.csv", "log.csv",
                     "metrics.json"):  # fmt: skip
            assert (part / name).is_file(), (k, name)
    for name in ("trajectory.csv", "setpoints.csv"):  # nothing that flies on one battery
        assert not (out / name).exists()
    for name in ("strokes.svg", "reference.csv", "log.csv", "ink.png", "metrics.json", "report.html"):
        assert (out / name).is_file(), name
    m = res.metrics
    assert [p["status"] for p in m["parts"]] == ["landed", "landed"]
    assert all(p["battery_share"] <= 0.8 + 1e-9 for p in m["parts"])
    assert len(m["joins"]) == 1
    j = m["joins"][0]
    # the second part resumed the circle on the point where the first stopped: ink on both sides
    # of it (parts this short, learned once, are mostly touch-down and lift: the benchmark's
    # minutes-long parts are where the join's quality is measured, docs/battery.md)
    assert j["coverage"] > 0.5, j
    logs = [read_flight_log(out / "parts" / f"part_{k}" / "log.csv") for k in (1, 2)]
    for log in logs:
        ink = log.cols("tip_x", "tip_y")[log.col("ink") > 0.5]
        # as placed: the positioning moves the whole drawing by about 3 mm (metrics: placement)
        assert np.min(np.linalg.norm(ink - j["xy_m"], axis=1)) < 0.008
    first = man["parts"][1]["join_xy_m"]
    np.testing.assert_allclose(first, j["xy_m"])
    html = (out / "report.html").read_text()
    assert "Parts (one battery each)" in html and "Joins" in html
    again: list[str] = []
    run_draw("shape:circle:r=0.035", out, cfg, say=again.append)
    reused = next(s for s in again if s.startswith("reused"))
    assert "setpoints (part 2)" in reused and "fly" in reused
