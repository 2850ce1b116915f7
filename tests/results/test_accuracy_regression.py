"""Our drawing accuracy under the simulator's default noise, held to what it is today.

A 40 x 30 mm rectangle (straight lines and four corners, ~1.6 s of drawing) through the whole
pipeline, as ``magnasketch draw`` runs it: plan, MPC, setpoints learned in the simulator, then the
flight with Lighthouse noise on (the default config), seed 0, which makes the numbers exact
repeats. Measured at the commit that added this test with
``magnasketch draw "shape:rect:w=0.04,h=0.03" --seed 0 -o out`` (seeds 1 and 2 in brackets, not
tested): spatial mean 0.53 mm (0.53, 0.53), p95 1.10 mm (1.29, 1.11), coverage 98.9 % (99.3,
99.3), stray ink 0, after alignment mean 0.43 mm. Re-measured when the default attitude-estimate
error (``sim.attitude_error_deg`` 0.5) and the Mellinger gains the flight writes against it came in
(docs/disturbance.md; with the error and the stock gains: 3.31 mm, coverage 26 %): spatial mean
0.94 mm (1.73, 1.15), p95 1.96 mm (4.46, 3.60), coverage 95.0 % (57.1, 76.8), stray ink 5.3 mm, after
alignment 0.52 mm (1.56, 0.86). The bounds are 1.4x those (for coverage, 1.4x
the uncovered share), so a change that makes the drawing twice as bad fails here.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from magnasketch.config import load_config
from magnasketch.pipeline import run_draw


@pytest.fixture(scope="module")
def metrics(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out: Path = tmp_path_factory.mktemp("rect")
    res = run_draw("shape:rect:w=0.04,h=0.03", out, load_config(), seed=0, say=lambda s: None)
    assert res.metrics["status"] == "ok"
    return res.metrics


def test_ink_spatial_error_holds(metrics: dict) -> None:
    assert metrics["spatial_error_mean_m"] < 1.4 * 0.94e-3
    assert metrics["spatial_error_p95_m"] < 1.4 * 1.96e-3
    assert metrics["aligned_spatial_error_mean_m"] < 1.4 * 0.52e-3


def test_ink_covers_the_strokes_and_nothing_else(metrics: dict) -> None:
    assert 1 - metrics["coverage"] < 1.4 * (1 - 0.950)
    assert metrics["stray_ink_m"] < 1.4 * 0.0053
    assert metrics["ink_length_m"] == pytest.approx(0.14, rel=0.05)  # the rectangle's perimeter
