"""The numbers report.html shows: one labelled set, one unit per kind (mm for errors and offsets,
s for times, % for shares, deg for angles), from metrics.json and the flight log.

Two kinds of error, never mixed: the *ink against the strokes* (what is on the board, measured
on the ink image; shown first) and the *body against its setpoints* (the drone's position
estimate against the commanded position, from the log). A verdict line sums up the first.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

Row = tuple[str, str]


def _num(m: Mapping[str, Any], key: str) -> float | None:
    v = m.get(key)
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


@dataclass
class ReportNumbers:
    """Verdict, warnings and table rows (label, value with unit) grouped by what they measure;
    ``other`` holds metrics this module does not know, under their raw keys."""

    verdict: str | None = None
    warnings: list[str] = field(default_factory=list)
    ink: list[Row] = field(default_factory=list)
    aligned: list[Row] = field(default_factory=list)
    body: list[Row] = field(default_factory=list)
    flight: list[Row] = field(default_factory=list)
    other: list[Row] = field(default_factory=list)


_KNOWN = {
    "status", "temporal_error_mean_m", "temporal_error_rows", "max_tilt_deg", "min_motor",
    "max_motor", "flight_s", "spatial_error_mean_m", "spatial_error_p95_m",
    "ink_to_stroke_mean_m", "stroke_to_ink_mean_m", "coverage", "stray_ink_m",
    "aligned_spatial_error_mean_m", "aligned_spatial_error_p95_m", "aligned_coverage",
    "aligned_stray_ink_m", "placement_yaw_deg", "placement_offset_m", "ink_length_m",
    "ink_extent_m", "scored_against", "temporal_error_against", "contact_as_planned",
    "contact_strokes", "contact_missed_strokes", "contact_late_touch_strokes",
    "contact_late_lift_strokes", "contact_worst_touch_delay_s", "contact_worst_lift_delay_s",
    "contact_unplanned_m", "contact_observed_share",
}  # fmt: skip


def _mm(v: float | None) -> str | None:
    return None if v is None else f"{v * 1e3:.2f} mm"


def _pct(v: float | None) -> str | None:
    return None if v is None else f"{v * 100:.1f} %"


def _add(rows: list[Row], label: str, value: str | None) -> None:
    if value is not None:
        rows.append((label, value))


def _contact(m: Mapping[str, Any]) -> str | None:
    """The contact check (``contact_*`` keys of refine/contact.py) in words, or None."""
    n = m.get("contact_strokes")
    if not isinstance(n, int):
        return None
    if m.get("contact_as_planned"):
        return f"as planned on all {n} strokes"
    share = _num(m, "contact_observed_share")
    if share is not None and share < 0.9:
        return f"not judged: the log covers {share * 100:.0f} % of the planned contact"
    parts = []
    for key, what in (("contact_missed_strokes", "skipped"),
                      ("contact_late_touch_strokes", "touched late"),
                      ("contact_late_lift_strokes", "lifted late")):  # fmt: skip
        k = m.get(key)
        if isinstance(k, int) and k:
            parts.append(f"{k} of {n} strokes {what}")
    drag = _num(m, "contact_unplanned_m")
    if drag:
        parts.append(f"{drag * 1e3:.0f} mm dragged between strokes")
    return ", ".join(parts) or "not as planned"


def _fmt_raw(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, Mapping):
        return ", ".join(f"{k} {_fmt_raw(x)}" for k, x in v.items())
    if isinstance(v, list | tuple):
        return ", ".join(_fmt_raw(x) for x in v)
    return str(v)


def report_numbers(
    metrics: Mapping[str, Any] | None,
    log_numbers: Mapping[str, float] | None = None,
    not_drawn: Sequence[str] = (),
    u_max: float = 1.0,
) -> ReportNumbers:
    """Everything the report states about a run, from ``metrics`` (metrics.json), the log's own
    figures ``log_numbers`` (:func:`magnasketch.results.report.log_metrics`, metres and
    seconds) and the drawing-stage notes ``not_drawn`` (shown as warnings). ``u_max``: the
    motor command limit, for the saturation warning."""
    m = dict(metrics or {})
    lg = dict(log_numbers or {})
    out = ReportNumbers()
    cov, mean, p95 = (
        _num(m, "coverage"),
        _num(m, "spatial_error_mean_m"),
        _num(m, "spatial_error_p95_m"),
    )
    flight_s = _num(m, "flight_s")
    if flight_s is None:
        flight_s = lg.get("flight_s")
    if cov is not None and mean is not None:
        v = f"Drew {cov * 100:.1f} % of the strokes, {mean * 1e3:.1f} mm from them on average"
        if p95 is not None:
            v += f" (95 % of the ink within {p95 * 1e3:.1f} mm)"
        out.verdict = v + (f", in {flight_s:.0f} s." if flight_s is not None else ".")

    status = m.get("status")
    if isinstance(status, str) and status != "ok":
        out.warnings.append(f"The flight did not end normally: status {status!r}.")
    top = _num(m, "max_motor")
    if top is not None and top >= 0.999 * u_max:
        out.warnings.append(
            f"Motors saturated: the largest motor command reached {top:.3g} (the limit is "
            f"{u_max:g}), so the controller had no thrust left to correct errors there."
        )
    if _num(m, "min_motor") is not None and float(m["min_motor"]) <= 1e-3:
        out.warnings.append("A motor command reached zero: the drone was at the edge of control.")
    if cov is not None and cov < 0.9:
        out.warnings.append(f"Only {cov * 100:.1f} % of the strokes were drawn.")
    out.warnings.extend(f"Not drawn from the input: {n}" for n in not_drawn)

    ink_len, stray = _num(m, "ink_length_m"), _num(m, "stray_ink_m")
    _add(out.ink, "Coverage of the strokes by ink", _pct(cov))
    _add(out.ink, "Ink distance from the strokes, mean", _mm(mean))
    _add(out.ink, "Ink distance from the strokes, 95th percentile", _mm(p95))
    _add(out.ink, "Ink to nearest stroke, mean", _mm(_num(m, "ink_to_stroke_mean_m")))
    _add(out.ink, "Stroke to nearest ink, mean", _mm(_num(m, "stroke_to_ink_mean_m")))
    if stray is not None:
        share = f" ({stray / ink_len * 100:.1f} % of the ink)" if ink_len else ""
        out.ink.append(("Stray ink (off the strokes)", f"{stray * 1e3:.1f} mm{share}"))
    _add(out.ink, "Ink drawn, total length", _mm(ink_len))

    off = m.get("placement_offset_m")
    if isinstance(off, Mapping):
        xy = [_num(off, k) for k in ("x", "y")]
        if None not in xy:
            out.aligned.append(("Placement offset of the ink (x, y)",
                                f"{xy[0] * 1e3:+.2f} mm, {xy[1] * 1e3:+.2f} mm"))  # fmt: skip
    yaw = _num(m, "placement_yaw_deg")
    _add(out.aligned, "Placement rotation of the ink", None if yaw is None else f"{yaw:+.2f} deg")
    _add(out.aligned, "Coverage after alignment", _pct(_num(m, "aligned_coverage")))
    _add(
        out.aligned,
        "Ink distance after alignment, mean",
        _mm(_num(m, "aligned_spatial_error_mean_m")),
    )
    _add(out.aligned, "Ink distance after alignment, 95th percentile",
         _mm(_num(m, "aligned_spatial_error_p95_m")))  # fmt: skip
    astray = _num(m, "aligned_stray_ink_m")
    if astray is not None:
        share = f" ({astray / ink_len * 100:.1f} % of the ink)" if ink_len else ""
        out.aligned.append(("Stray ink after alignment", f"{astray * 1e3:.1f} mm{share}"))

    te = m.get("temporal_error_mean_m")
    if isinstance(te, Mapping):
        for ax in ("x", "y", "z"):
            _add(out.body, f"Mean |{ax} error| at each instant (estimate vs setpoint)",
                 _mm(_num(te, ax)))  # fmt: skip
    elif lg:
        for ax in ("x", "y", "z"):
            _add(out.body, f"Mean |{ax} error| at each instant (estimate vs setpoint)",
                 _mm(lg.get(f"mean_abs_{ax}_m")))  # fmt: skip
    _add(out.body, "Path distance from the setpoint path, mean", _mm(lg.get("spatial_mean_m")))
    _add(
        out.body,
        "Path distance from the setpoint path, 95th percentile",
        _mm(lg.get("spatial_p_m")),
    )
    _add(out.body, "Path distance from the setpoint path, max", _mm(lg.get("spatial_max_m")))

    _add(out.flight, "Status", status if isinstance(status, str) else None)
    _add(
        out.flight,
        "Flight time (take-off to landing)",
        None if flight_s is None else f"{flight_s:.1f} s",
    )
    _add(
        out.flight,
        "Drawing time (pen-down phase)",
        None if "draw_s" not in lg else f"{lg['draw_s']:.1f} s",
    )
    if m.get("scored_against") == "trajectory":
        out.warnings.append("The ink was scored against the trajectory's pen-down path, not the "
                            "drawing's strokes (no strokes.svg was found).")  # fmt: skip
    _add(out.flight, "Stylus contact (from the estimate)", _contact(m))
    if m.get("contact_as_planned") is False and _num(m, "contact_observed_share") is not None \
            and float(m["contact_observed_share"]) >= 0.9:  # fmt: skip
        out.warnings.append(f"The stylus did not touch and lift as planned: {_contact(m)}.")
    tilt = _num(m, "max_tilt_deg")
    _add(out.flight, "Largest tilt", None if tilt is None else f"{tilt:.1f} deg")
    lo = _num(m, "min_motor")
    if lo is not None and top is not None:
        out.flight.append(
            (f"Motor commands, least to largest (limit {u_max:g})", f"{lo:.2f} to {top:.2f}")
        )

    for k, v in m.items():
        if k not in _KNOWN:
            out.other.append((k, _fmt_raw(v)))
    return out
