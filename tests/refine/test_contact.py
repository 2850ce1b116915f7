"""The stylus contact check: touched and lifted where planned, from the estimated tip alone."""

from __future__ import annotations

import numpy as np

from magnasketch.config import load_config, override
from magnasketch.refine.contact import check_contact, touch_height_m

DT = 0.01


def _plan(n: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """Two strokes, samples 100-250 and 350-500; the tip 20 mm up between them, -3 mm pressed
    on them, moving 0.1 m/s in x all along."""
    inking = np.zeros(n, bool)
    inking[100:250] = inking[350:500] = True
    tip = np.zeros((n, 3))
    tip[:, 0] = 0.1 * DT * np.arange(n)
    tip[:, 2] = np.where(inking, 0.001, 0.02)
    return tip, inking


def test_a_flight_as_planned_passes() -> None:
    tip, inking = _plan()
    c = check_contact(tip, tip[:, 2], np.ones(len(tip), bool), inking, DT)
    assert c.as_planned and c.strokes == 2
    assert "as planned: 2 strokes" in c.line()
    assert c.metrics()["contact_missed_strokes"] == 0


def test_late_touch_late_lift_a_skipped_stroke_and_a_drag_are_each_named() -> None:
    tip, inking = _plan()
    tip[100:130, 2] = 0.006  # touches 0.30 s late
    tip[250:280, 2] = 0.002  # lifts 0.30 s late
    tip[350:500, 2] = np.where(np.arange(150) % 3 == 0, 0.0, 0.004)  # skips: a third in contact
    tip[290:330, 2] = 0.0  # drags between the strokes (beyond the 0.15 s tolerance)
    c = check_contact(tip, tip[:, 2], np.ones(len(tip), bool), inking, DT)
    assert not c.as_planned
    assert c.late_touch == [1] and abs(c.worst_touch_delay_s - 0.30) < 0.011
    assert c.late_lift == [1] and abs(c.worst_lift_delay_s - 0.30) < 0.011
    assert c.missed == [2]
    # beyond the 0.15 s tolerance, at 1 mm a sample: the late lift's last 15 samples, the drag's 40
    assert abs(c.unplanned_m - 0.053) < 0.003
    line = c.line()
    assert "touched late on 1" in line and "lifted late after 1" in line
    assert "strokes 2 skipped" in line and "dragged" in line


def test_what_the_log_does_not_cover_is_not_judged() -> None:
    tip, inking = _plan()
    tip[100:250, 2] = 0.02  # would be a skipped stroke ...
    seen = np.ones(len(tip), bool)
    seen[100:250] = False  # ... but the log does not cover it
    c = check_contact(tip, tip[:, 2], seen, inking, DT)
    assert not c.missed and not c.as_planned and abs(c.observed_share - 0.5) < 1e-9
    assert "not judged, the log covers 50%" in c.line()
    assert not check_contact(tip, tip[:, 2], np.zeros(len(tip), bool), inking, DT).observed


def test_the_touch_height_is_where_the_magnet_lets_go_plus_the_noise() -> None:
    cfg = load_config()
    assert abs(touch_height_m(cfg) - (0.03 / 20 + 0.001)) < 1e-9
    weak = override(cfg, {"model": {"magnet_pull_N": 0.015}})
    assert touch_height_m(weak) < touch_height_m(cfg)
