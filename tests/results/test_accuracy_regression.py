"""Our drawing accuracy under the simulator's default noise, held to what it is today.

A 40 x 30 mm rectangle (straight lines and four corners, ~1.6 s of drawing) through the whole
pipeline, as ``magnasketch draw`` runs it: plan, MPC, setpoints learned in the simulator, then the
flight with Lighthouse noise on (the default config, but no offset between the board's
calibration and the flight: that one moves the whole drawing, see the last test), seed 0, which
makes the numbers exact repeats. Measured at the commit that added this test with
``magnasketch draw "shape:rect:w=0.04,h=0.03" --seed 0 -o out`` (seeds 1 and 2 in brackets, not
tested): spatial mean 0.53 mm (0.53, 0.53), p95 1.10 mm (1.29, 1.11), coverage 98.9 % (99.3,
99.3), stray ink 0, after alignment mean 0.43 mm. The bounds are 1.4x those (for coverage, 1.4x
the uncovered share), so a change that makes the drawing twice as bad fails here. With the
calibration's placement error that came later (seed 0, the same command with the flight offset
off): 0.51 mm, p95 1.12 mm, coverage 99.6 %, stray ink 0, aligned 0.45 mm: inside the bounds.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from magnasketch.config import load_config, override
from magnasketch.pipeline import run_draw
from magnasketch.sim.vehicle import VirtualCrazyflie

RECT = "shape:rect:w=0.04,h=0.03"
NO_OFFSET = {"sim": {"lighthouse_flight_offset_m": [0.0, 0.0, 0.0]}}


@pytest.fixture(scope="module")
def metrics(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out: Path = tmp_path_factory.mktemp("rect")
    res = run_draw(RECT, out, override(load_config(), NO_OFFSET), seed=0, say=lambda s: None)
    assert res.metrics["status"] == "ok"
    return res.metrics


def test_ink_spatial_error_holds(metrics: dict) -> None:
    assert metrics["spatial_error_mean_m"] < 1.4 * 0.53e-3
    assert metrics["spatial_error_p95_m"] < 1.4 * 1.10e-3
    assert metrics["aligned_spatial_error_mean_m"] < 1.4 * 0.43e-3


def test_ink_covers_the_strokes_and_nothing_else(metrics: dict) -> None:
    assert 1 - metrics["coverage"] < 1.4 * (1 - 0.989)
    assert metrics["stray_ink_m"] < 0.001  # a stray millimetre is not a regression of 0
    assert metrics["ink_length_m"] == pytest.approx(0.14, rel=0.05)  # the rectangle's perimeter


def test_a_drawing_moved_by_the_positioning_is_still_the_same_shape(tmp_path: Path) -> None:
    """With the default offset between calibrating the board and this flight (seed 2: 3.6 /
    -1.6 / 0.2 mm) and the default calibration placement error, the ink moves as a whole: the
    alignment finds the shift the positioning made and the shape holds (measured with
    ``run_draw(RECT, out, load_config(), seed=2)``: aligned mean 0.69 mm, coverage
    99.3 %, shift (-2.95, +2.20) mm; as placed 2.2 mm, coverage 14 %)."""
    cfg = load_config()
    m = run_draw(RECT, tmp_path, cfg, seed=2, say=lambda s: None).metrics
    offset = VirtualCrazyflie(cfg, seed=2).estimator.flight_offset  # estimate = truth + offset
    shift = m["placement_offset_m"]
    assert shift["x"] == pytest.approx(-offset[0], abs=1e-3)
    assert shift["y"] == pytest.approx(-offset[1], abs=1e-3)
    # the bound is 1.4x the first measurement (0.52 mm, before the placement error)
    assert m["aligned_spatial_error_mean_m"] < 1.4 * 0.52e-3 and m["aligned_coverage"] > 0.98
    assert m["spatial_error_mean_m"] > 2 * m["aligned_spatial_error_mean_m"]  # as placed: worse
