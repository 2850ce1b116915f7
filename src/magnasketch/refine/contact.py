"""Did the stylus touch and lift where planned? Read from the estimate a real drone reports.

Per trajectory sample (board frame, m): the stylus is taken as on the board where the estimated
rigid tip (:func:`magnasketch.refine.measure.estimated_tip`: estimate + attitude, the arm not
compressed) is at or below ``touch_z_m`` (1.5 mm above the surface: between strokes the planner
lifts it by ``planning.lift_height_m``, 20 mm by default, and pressing puts it below 0). The
planned contact is the reference's ink samples. Per planned stroke:

- touched late: the first contact came more than ``tolerance_s`` after the stroke began;
- lifted late: contact lasted more than ``tolerance_s`` past the stroke's end;
- missed: under half the stroke's observed samples were in contact (the stylus skipped);

and anywhere else, contact more than ``tolerance_s`` from every stroke is unplanned: the stylus
dragged on the board between strokes, its length summed along the estimated tip. Samples the log
does not cover count as neither.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

TOUCH_Z_M = 0.0015
TOLERANCE_S = 0.15


@dataclass
class ContactCheck:
    """The check of one flight. Times in s, lengths in m; stroke numbers from 1."""

    strokes: int
    missed: list[int] = field(default_factory=list)
    late_touch: list[int] = field(default_factory=list)
    late_lift: list[int] = field(default_factory=list)
    worst_touch_delay_s: float = 0.0
    worst_lift_delay_s: float = 0.0
    unplanned_m: float = 0.0
    observed_share: float = 1.0
    """Share of the planned contact samples the log covers."""

    @property
    def observed(self) -> bool:
        """The log covers at least 90 % of the planned contact: the check speaks for the flight."""
        return self.observed_share >= 0.9

    @property
    def as_planned(self) -> bool:
        """Every stroke touched and lifted within the tolerance, no unplanned contact."""
        return self.observed and not (self.missed or self.late_touch or self.late_lift
                                      or self.unplanned_m > 0.002)  # fmt: skip

    def line(self) -> str:
        """One line for the flight's report."""
        if not self.observed:
            return (f"stylus contact: not judged, the log covers {self.observed_share:.0%} of the "
                    "planned contact")  # fmt: skip
        if self.as_planned:
            return (f"stylus contact as planned: {self.strokes} strokes touched and lifted within "
                    f"{TOLERANCE_S:g} s")  # fmt: skip
        parts = []
        if self.missed:
            parts.append(f"strokes {_nums(self.missed)} skipped (under half in contact)")
        if self.late_touch:
            parts.append(f"touched late on {_nums(self.late_touch)} (up to "
                         f"{self.worst_touch_delay_s:.2f} s)")  # fmt: skip
        if self.late_lift:
            parts.append(f"lifted late after {_nums(self.late_lift)} (up to "
                         f"{self.worst_lift_delay_s:.2f} s)")  # fmt: skip
        if self.unplanned_m > 0.002:
            parts.append(f"{self.unplanned_m * 1e3:.0f} mm dragged on the board between strokes")
        return f"stylus contact not as planned ({self.strokes} strokes): " + "; ".join(parts)

    def metrics(self) -> dict[str, float | int | bool]:
        """Keys for metrics.json (``contact_*``)."""
        return {
            "contact_as_planned": self.as_planned,
            "contact_strokes": self.strokes,
            "contact_missed_strokes": len(self.missed),
            "contact_late_touch_strokes": len(self.late_touch),
            "contact_late_lift_strokes": len(self.late_lift),
            "contact_worst_touch_delay_s": self.worst_touch_delay_s,
            "contact_worst_lift_delay_s": self.worst_lift_delay_s,
            "contact_unplanned_m": self.unplanned_m,
        "contact_observed_share": self.observed_share,
        }


def _nums(ks: list[int]) -> str:
    return ", ".join(map(str, ks[:6])) + (f" and {len(ks) - 6} more" if len(ks) > 6 else "")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of True."""
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def check_contact(tip_m: np.ndarray, observed: np.ndarray, inking: np.ndarray, dt_s: float,
                  touch_z_m: float = TOUCH_Z_M, tolerance_s: float = TOLERANCE_S
                  ) -> ContactCheck:  # fmt: skip
    """The check (module doc) of estimated tips ``tip_m`` (N, 3) at the trajectory's samples,
    ``observed`` (N,) where the log covers them, against the planned contact ``inking`` (N,)."""
    tip = np.asarray(tip_m, float)
    obs = np.asarray(observed, bool) & np.all(np.isfinite(tip), axis=1)
    inking = np.asarray(inking, bool)
    strokes = _runs(inking)
    out = ContactCheck(len(strokes), observed_share=float(obs[inking].mean()) if inking.any() else 0.0)
    if not obs[inking].any():
        return out
    down = obs & (tip[:, 2] <= touch_z_m)
    tol = int(round(tolerance_s / dt_s))
    near = np.zeros(len(tip), bool)
    for k, (a, b) in enumerate(strokes, 1):
        near[max(a - tol, 0) : b + tol] = True
        seen = obs[a:b]
        if not seen.any():
            continue
        on = down[a:b]
        if on[seen].mean() < 0.5:
            out.missed.append(k)
            continue
        delay = int(np.argmax(on)) * dt_s
        if delay > tolerance_s:
            out.late_touch.append(k)
        out.worst_touch_delay_s = max(out.worst_touch_delay_s, delay)
        after = down[b:]
        lift = (int(np.argmin(after)) if not after.all() else len(after)) * dt_s
        if lift > tolerance_s:
            out.late_lift.append(k)
        out.worst_lift_delay_s = max(out.worst_lift_delay_s, lift)
    stray = down & ~near
    if stray.any():
        steps = np.linalg.norm(np.diff(tip[:, 0:2], axis=0), axis=1)
        both = stray[1:] & stray[:-1]
        out.unplanned_m = float(np.nansum(steps[both]))
    return out
