"""Flight metrics from a log: temporal and spatial error, coverage, stray ink, tilt, motors."""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES, FlightLog
from magnasketch.results.metrics import compute_metrics, spatial_metrics, strokes_from_trajectory


def _log(est: np.ndarray, sp: np.ndarray, tip: np.ndarray, ink: np.ndarray) -> FlightLog:
    n = len(est)
    d = np.full((n, len(FLIGHTLOG_HEADER)), np.nan)
    c = {k: i for i, k in enumerate(FLIGHTLOG_HEADER)}
    d[:, c["t"]] = np.arange(n) * 0.01
    d[:, c["mode"]] = MODES.index("draw")
    d[:, c["est_x"] : c["est_z"] + 1] = est
    d[:, c["sp_x"] : c["sp_z"] + 1] = sp
    d[:, c["tip_x"]], d[:, c["tip_y"]] = tip[:, 0], tip[:, 1]
    d[:, c["ink"]] = ink
    for k in ("m1", "m2", "m3", "m4"):
        d[:, c[k]] = 0.6
    d[:, c["roll_deg"]], d[:, c["pitch_deg"]] = 3.0, 4.0
    return FlightLog(d)


def test_metrics_known_values() -> None:
    n = 101
    x = np.linspace(0, 0.1, n)
    sp = np.column_stack([x, np.zeros(n), np.zeros(n)])
    est = sp + [0.01, -0.002, 0.001]
    tip = np.column_stack([x, np.full(n, 0.001)])  # ink 1 mm off the stroke
    ink = (x <= 0.05).astype(float)  # only the first half inked
    m = compute_metrics(_log(est, sp, tip, ink), [sp[:, :2]])
    assert m["temporal_error_mean_m"] == pytest.approx({"x": 0.01, "y": 0.002, "z": 0.001})
    assert m["coverage"] == pytest.approx(0.5 + 0.002 / 0.1, abs=0.02)  # ink within 2 mm
    assert m["stray_ink_m"] == 0.0
    assert m["ink_to_stroke_mean_m"] == pytest.approx(0.001, abs=1e-6)
    assert m["max_tilt_deg"] == pytest.approx(5.0, abs=0.01)  # acos(cos 3 cos 4)
    assert m["min_motor"] == m["max_motor"] == pytest.approx(0.6)


def test_spatial_stray_ink_and_strokes_from_trajectory() -> None:
    stroke = np.array([[0.0, 0.0], [0.1, 0.0]])
    stray = np.array([[0.0, 0.05], [0.03, 0.05]])  # 3 cm of ink drawn during a "pen-up"
    m = spatial_metrics([stroke.copy(), stray], [stroke])
    assert m["stray_ink_m"] == pytest.approx(0.03, abs=1e-3)
    assert m["coverage"] == pytest.approx(1.0)
    pos = np.array([[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0.02], [0.03, 0, 0], [0.04, 0, 0]])
    strokes = strokes_from_trajectory(pos.astype(float))
    assert [len(s) for s in strokes] == [2, 2]
