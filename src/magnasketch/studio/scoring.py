"""Scoring the ink in the page: ``magnasketch score``'s library call on a photo of the board (an
upload) or on a drawing folder (its ink.png), against the drawing's strokes, with the numbers
``score`` prints (the report's own :func:`~magnasketch.results.report_numbers.report_numbers`).
Runs in the studio's worker process."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def score_numbers(target: Path, strokes_svg: Path) -> dict[str, Any]:
    """Score ``target`` (photo, ink image or drawing folder) against ``strokes_svg``: what was
    scored, the notes, the verdict and the labelled rows (errors in mm, shares in %)."""
    from magnasketch.results.report_numbers import report_numbers
    from magnasketch.score.run import score

    s = score(target, strokes_svg)
    nums = report_numbers(s.metrics)
    return {
        "source": s.source,
        "notes": list(s.notes),
        "verdict": nums.verdict,
        "tables": [["As placed", nums.ink], ["After the best rigid alignment", nums.aligned]],
        "metrics": s.metrics,
    }
