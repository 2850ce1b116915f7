"""The metrics of a drawing flown in parts: the whole board's ink, each part, each join.

``metrics.json`` of the whole drawing has the usual keys (:mod:`magnasketch.results.metrics`,
from the parts' logs joined) scored against every stroke, plus ``parts`` (per part: status,
planned and flown motor time (s), share of a battery, its own coverage and spatial mean against
its own strokes) and ``joins`` (per part after the first: the ink within :data:`JOIN_RADIUS_M` of
the point where it resumes, after the best rigid fit of the whole ink onto the strokes, as the
``aligned_*`` keys: a join is about the ink meeting itself). Board frame, metres.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

JOIN_RADIUS_M = 0.01
"""The ink within this distance of a join is scored as the join's."""


def whole_metrics(log_csv: Path, strokes: Sequence[np.ndarray], flights: Sequence[Any],
                  results: Sequence[Any], share: Callable[[float], float]) -> dict[str, Any]:  # fmt: skip
    """The joined log ``log_csv`` scored against ``strokes``; ``flights``: the parts
    (:class:`~magnasketch.flight.parts.PartFlight`: index, folder with its metrics.json,
    strokes, planned flight_s), ``results`` the flights' results in order (fewer if it stopped),
    ``share(flight_s)`` the share of a battery that many seconds use."""
    from magnasketch.flightlog import read_flight_log
    from magnasketch.results.metrics import compute_metrics, drawn_paths

    log = read_flight_log(log_csv)
    strokes = [np.asarray(s, float) for s in strokes]
    ok = len(results) == len(flights) and all(r.status == "landed" for r in results)
    m: dict[str, Any] = compute_metrics(log, strokes, status="ok" if ok else "stopped")
    m["scored_against"] = "strokes"
    rows = []
    for part, r in zip(flights, results, strict=False):
        f = Path(part.folder) / "metrics.json"
        pm = json.loads(f.read_text()) if f.is_file() else {}
        rows.append({"index": part.index, "status": r.status, "reason": r.reason,
                     "planned_flight_s": part.flight_s, "flight_s": pm.get("flight_s"),
                     "battery_share": share(part.flight_s), "coverage": pm.get("coverage"),
                     "spatial_error_mean_m": pm.get("spatial_error_mean_m")})  # fmt: skip
    m["parts"] = rows
    drawn = aligned_ink(drawn_paths(log), strokes)
    m["joins"] = [join_metrics(drawn, strokes, xy) for xy in join_points(flights[: len(results)])]
    return m


def aligned_ink(drawn: list[np.ndarray], strokes: list[np.ndarray]) -> list[np.ndarray]:
    """The ink polylines moved by the best rigid fit of all of it onto the strokes (the
    ``aligned_*`` metrics' fit): the joins are scored on the drawing's continuity, not on where
    the positioning put the whole drawing, which the whole-drawing metrics score."""
    from magnasketch.results.alignment import fit_placement
    from magnasketch.results.metrics import FIT_STEP_M, densify

    ink = [d for d in drawn if len(d) > 1]
    if not ink or not strokes:
        return drawn
    pts = np.vstack([densify(d)[0] for d in ink])
    sp = np.vstack([densify(np.asarray(s, float)[:, :2])[0] for s in strokes])
    placed, _ = fit_placement(
        pts, sp, ink_dense=np.vstack([densify(d, FIT_STEP_M)[0] for d in ink]),
        strokes_dense=np.vstack([densify(np.asarray(s, float)[:, :2], FIT_STEP_M)[0] for s in strokes]),
    )  # fmt: skip
    return [placed.to_strokes(d) for d in ink]


def join_points(flights: Sequence[Any]) -> list[tuple[float, float]]:
    """Where each part after the first starts (board frame, m): its first stroke's first point."""
    return [(float(p.strokes[0][0][0]), float(p.strokes[0][0][1])) for p in flights[1:] if p.strokes]


def join_metrics(drawn: list[np.ndarray], strokes: list[np.ndarray], xy: tuple[float, float],
                 radius_m: float = JOIN_RADIUS_M) -> dict[str, Any]:  # fmt: skip
    """Around the join ``xy`` (board frame, m): ``coverage`` (share of the strokes within
    ``radius_m`` with ink within 2 mm), ``stray_ink_m`` (length of the ink within ``radius_m``
    farther than 2 mm from every stroke) and ``gap_m`` (stroke length there without ink)."""
    from scipy.spatial import cKDTree

    from magnasketch.results.metrics import NEAR_M, SAMPLE_M, densify

    c = np.asarray(xy, float)
    out: dict[str, Any] = {"xy_m": [float(c[0]), float(c[1])], "radius_m": radius_m}
    dense = [densify(np.asarray(s, float)[:, :2]) for s in strokes]
    sp = np.vstack([p for p, _ in dense])
    sw = np.concatenate([w for _, w in dense])
    near = np.linalg.norm(sp - c, axis=1) <= radius_m
    ink = [densify(d) for d in drawn if len(d) > 1]
    pts = np.vstack([p for p, _ in ink]) if ink else np.zeros((0, 2))
    wts = np.concatenate([w for _, w in ink]) if ink else np.zeros(0)
    sel = np.linalg.norm(pts - c, axis=1) <= radius_m
    if not near.any():
        return {**out, "coverage": None, "stray_ink_m": float(wts[sel].sum()), "gap_m": None}
    if not sel.any():
        return {**out, "coverage": 0.0, "stray_ink_m": 0.0, "gap_m": float(sw[near].sum())}
    bare = cKDTree(pts[sel]).query(sp[near])[0] > NEAR_M
    stray = cKDTree(sp).query(pts[sel])[0] > NEAR_M
    w = sw[near] if sw[near].sum() > 0 else np.full(int(near.sum()), SAMPLE_M)
    return {**out, "coverage": float(1.0 - w[bare].sum() / w.sum()),
            "stray_ink_m": float(wts[sel][stray].sum()), "gap_m": float(w[bare].sum())}  # fmt: skip
