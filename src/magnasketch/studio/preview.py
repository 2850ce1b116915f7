"""The preview before anything flies: ``draw``'s strokes and plan stages, run into the drawing
folder's ``preview/`` (the rehearsal then draws into the folder itself from the start, as
``draw`` into a new folder does: a reused stage is read back from its file, rounded), and the
numbers the page shows. Runs in a worker process (:mod:`magnasketch.studio.jobs`), never in the
server's loop.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.studio.inputs import Choice

PREVIEW = "preview"
"""The sub-folder of a drawing folder the preview's stages write."""
MAX_CANVAS_POINTS = 4000
"""Points sent to the page for its live canvas (strokes are thinned to this many in total)."""


def flight_estimate_s(draw_s: float, cfg: Any) -> float:
    """Take-off to landed (s) for a drawing of ``draw_s`` s: the allowance the flight plan makes
    (:func:`magnasketch.flight.safety.check_trajectory`'s ``total_s``) for the moves around it,
    at the approach height above the board (the trajectory is not needed for that)."""
    f = cfg.flight
    hover_z = f.approach_height_m
    hl = (f.takeoff_height_m / f.takeoff_speed_mps + 2 * 0.5 / f.goto_speed_mps
          + f.approach_height_m / f.descend_speed_mps + f.lift_height_m / f.goto_speed_mps
          + hover_z / f.land_speed_mps + 5 * f.settle_s)  # fmt: skip
    return draw_s + f.hold_s + hl


def make_preview(choice: Choice, folder: Path) -> dict[str, Any]:
    """Strokes (``strokes.svg``, ``preview.png``) and plan (``reference.csv``) of ``choice`` in
    ``folder/preview`` by ``draw``'s own stages (settings from ``folder/settings.toml``); returns the page's numbers: strokes in board mm (centre
    origin, y up), lengths in m, times in s, the batteries, notes and the equivalent command."""
    from magnasketch.pipeline import stages
    from magnasketch.planning.summary import summarize

    settings = folder / "settings.toml"
    cfg = choice.config(settings)
    said: list[str] = []
    run = stages.DrawRun.open(choice.spec, folder / PREVIEW, cfg, said.append, None)
    drawing, notes, key = stages.strokes(run)
    ref, _ = stages.reference(run, drawing, key)
    plan = summarize(ref)
    flight_s = flight_estimate_s(plan.duration_s, cfg)
    from magnasketch.planning.battery import BatteryModel

    battery_s = BatteryModel.from_config(cfg).budget_s  # what draw splits the parts by
    return {
        "strokes_mm": _thin([np.asarray(s) * 1e3 for s in drawing.strokes]),
        "board_mm": [v * 1e3 for v in drawing.board_size_m],
        "start_mm": [v * 1e3 for v in cfg.drawing.start_xy_m],
        "summary": drawing.summary(),
        "plan": plan.as_dict(),
        "flight_s": flight_s,
        "batteries": max(1, math.ceil(flight_s / battery_s)),
        "battery_s": battery_s,
        "notes": [*cfg.warnings, *notes],
        "command": "magnasketch " + " ".join(_quote(a) for a in choice.cli_args(settings, folder)),
    }


def _thin(strokes: list[np.ndarray]) -> list[list[list[float]]]:
    """Every stroke as [[x, y], ...] mm rounded to 0.1 mm, thinned evenly to at most
    :data:`MAX_CANVAS_POINTS` points in all (ends kept)."""
    total = sum(len(s) for s in strokes) or 1
    step = max(1, math.ceil(total / MAX_CANVAS_POINTS))
    out = []
    for s in strokes:
        idx = sorted({*range(0, len(s), step), len(s) - 1}) if len(s) else []
        out.append([[round(float(s[i, 0]), 1), round(float(s[i, 1]), 1)] for i in idx])
    return out


def _quote(a: str) -> str:
    import shlex

    return shlex.quote(a)
