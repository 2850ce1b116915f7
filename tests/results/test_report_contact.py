"""The report states the stylus contact check in words, and warns when it was not as planned."""

from __future__ import annotations

from magnasketch.results.report_numbers import report_numbers

BASE = {"coverage": 0.99, "spatial_error_mean_m": 0.0005, "spatial_error_p95_m": 0.001,
        "scored_against": "strokes"}  # fmt: skip


def _contact_row(n) -> str:  # noqa: ANN001
    return dict(n.flight)["Stylus contact (from the estimate)"]


def test_a_contact_as_planned_is_one_row_and_no_warning() -> None:
    n = report_numbers({**BASE, "contact_as_planned": True, "contact_strokes": 4,
                        "contact_observed_share": 1.0})  # fmt: skip
    assert _contact_row(n) == "as planned on all 4 strokes"
    assert not any("stylus" in w for w in n.warnings)
    assert not any(k.startswith("contact_") or k == "scored_against" for k, _ in n.other)


def test_skips_and_drags_are_named_and_warned_about() -> None:
    n = report_numbers({**BASE, "contact_as_planned": False, "contact_strokes": 4,
                        "contact_missed_strokes": 2, "contact_late_lift_strokes": 1,
                        "contact_unplanned_m": 0.41, "contact_observed_share": 1.0})  # fmt: skip
    row = _contact_row(n)
    assert row == "2 of 4 strokes skipped, 1 of 4 strokes lifted late, 410 mm dragged between strokes"
    assert any(w.startswith("The stylus did not touch and lift as planned: 2 of 4") for w in n.warnings)


def test_a_flight_scored_against_its_trajectory_says_so() -> None:
    n = report_numbers({**BASE, "scored_against": "trajectory"})
    assert any("pen-down path, not the drawing's strokes" in w for w in n.warnings)
