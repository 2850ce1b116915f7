"""Did the stylus touch and lift where planned? Read from the estimate a real drone reports.

Per trajectory sample (board frame, m): the height is the estimated body's, in the convention of
the trajectory (0 where the stylus at rest just touches the board). The stylus counts as on the
board where that height is at or below ``touch_z_m``: by default the height at which the magnet
lets go, ``model.magnet_pull_N / model.arm_k_vertical_Npm`` (what ``identify`` measured; 1.5 mm
for the defaults), plus 1 mm for the estimate's noise. Between strokes the planner lifts it by
``planning.lift_height_m`` (20 mm by default). The planned contact is the reference's ink
samples. Per planned stroke:

- touched late: the first contact came more than ``tolerance_s`` after the stroke began;
- lifted late: contact lasted more than ``tolerance_s`` past the stroke's end;
- missed: under half the stroke's observed samples were in contact (the stylus skipped);

and anywhere else, contact more than ``tolerance_s`` from every stroke is unplanned: the stylus
dragged on the board between strokes, its length summed along the estimated tip (x, y). Samples
the log does not cover count as neither.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from magnasketch.config import Config
from magnasketch.trajectory import Trajectory

TOLERANCE_S = 0.15
NOISE_MARGIN_M = 0.001


def touch_height_m(cfg: Config) -> float:
    """The height (m, trajectory convention) up to which the stylus counts as on the board."""
    m = cfg.model
    hold = m.magnet_pull_N / m.arm_k_vertical_Npm if m.arm_k_vertical_Npm > 0 else 0.0
    return float(min(hold, 0.01) + NOISE_MARGIN_M)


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


def check_contact(tip_xy_m: np.ndarray, z_m: np.ndarray, observed: np.ndarray,
                  inking: np.ndarray, dt_s: float, touch_z_m: float = 0.0025,
                  tolerance_s: float = TOLERANCE_S) -> ContactCheck:  # fmt: skip
    """The check (module doc) at the trajectory's samples: estimated tips ``tip_xy_m`` (N, 2),
    heights ``z_m`` (N,), ``observed`` (N,) where the log covers them, against the planned
    contact ``inking`` (N,)."""
    tip = np.column_stack([np.asarray(tip_xy_m, float)[:, 0:2], np.asarray(z_m, float)])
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


def check_flight(run_dir: Path, traj: Trajectory, reference: Path, cfg: Config
                 ) -> ContactCheck | None:  # fmt: skip
    """The check of the flight logged in ``run_dir``/log.csv, flying ``traj`` for the reference
    in ``reference`` (a draw output's reference.csv), added to ``run_dir``/metrics.json; None
    when there is no log or the reference does not belong to ``traj``."""
    import json

    from magnasketch.compensation import ink_weight
    from magnasketch.fileio import atomic_write_text
    from magnasketch.flight.run import json_default
    from magnasketch.flightlog import read_flight_log
    from magnasketch.reference import read_reference
    from magnasketch.refine.measure import sample_flight, tip_body_m

    try:
        log = read_flight_log(run_dir / "log.csv")
        ref = read_reference(reference, dt=traj.dt)
    except Exception:  # noqa: BLE001 - nothing logged, or no usable reference: nothing to judge
        return None
    if len(ref.pos) != len(traj):
        return None
    sampled = sample_flight(log, len(traj), traj.dt, cfg.flight.hold_s, tip_body_m(cfg))
    out = check_contact(sampled.tip, sampled.body[:, 2], sampled.observed, ink_weight(ref),
                        traj.dt, touch_height_m(cfg))  # fmt: skip
    f = run_dir / "metrics.json"
    if f.is_file():
        try:
            m = json.loads(f.read_text())
        except (OSError, ValueError):
            m = {}
        m.update(out.metrics())
        atomic_write_text(f, json.dumps(m, indent=2, default=json_default) + "\n")
    return out
