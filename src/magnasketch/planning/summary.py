"""What a reference asks of the drone, measured on its samples."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from magnasketch.reference import Reference

GRAVITY_MPS2 = 9.81  # only for the tilt estimate shown to the user


@dataclass(frozen=True)
class PlanSummary:
    """Times in s, lengths in m, speeds in m/s, accelerations in m/s^2, tilt in degrees."""

    duration_s: float
    pen_down_s: float
    pen_up_s: float
    strokes: int
    lifts: int
    pen_down_length_m: float
    pen_up_length_m: float
    max_speed_mps: float
    max_pen_down_speed_mps: float
    max_accel_mps2: float
    max_tilt_deg: float
    max_jerk_mps3: float
    samples: int

    def as_dict(self) -> dict[str, float | int]:
        """The summary as a plain dict (for JSON or tables)."""
        return asdict(self)

    def lines(self) -> list[str]:
        """Human-readable lines, one per quantity."""
        return [
            f"drawing time      {self.duration_s:8.2f} s ({self.samples} samples)",
            f"pen-down time     {self.pen_down_s:8.2f} s over {self.pen_down_length_m:.3f} m",
            f"pen-up time       {self.pen_up_s:8.2f} s over {self.pen_up_length_m:.3f} m",
            f"strokes / lifts   {self.strokes:8d} / {self.lifts}",
            f"max speed         {self.max_speed_mps:8.3f} m/s "
            f"(pen down {self.max_pen_down_speed_mps:.3f} m/s)",
            f"max acceleration  {self.max_accel_mps2:8.3f} m/s^2 (tilt ~{self.max_tilt_deg:.1f} deg, "
            f"jerk {self.max_jerk_mps3:.3g} m/s^3)",
        ]


def pen_runs(pen: np.ndarray) -> list[tuple[int, int]]:
    """(first, last+1) sample indices of each run with the pen down."""
    down = np.asarray(pen) > 0.5
    edges = np.diff(np.concatenate([[0], down.astype(int), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0], strict=True))


def summarize(ref: Reference) -> PlanSummary:
    """Summary of ``ref`` from its samples (works for any Reference, planned or read)."""
    n = len(ref)
    dt = ref.dt
    down = ref.pen > 0.5
    step = np.linalg.norm(np.diff(ref.pos, axis=0), axis=1) if n > 1 else np.zeros(0)
    step_down = down[:-1] & down[1:]
    speed = np.linalg.norm(ref.vel, axis=1)
    acc_xy = np.linalg.norm(ref.acc[:, :2], axis=1)
    tilt = np.degrees(np.arctan2(acc_xy, np.maximum(GRAVITY_MPS2 + ref.acc[:, 2], 1e-9)))
    runs = pen_runs(ref.pen)
    duration = float(ref.t[-1] - ref.t[0]) if n > 1 else 0.0
    pen_down = float(down.sum()) * dt
    return PlanSummary(
        duration_s=duration,
        pen_down_s=min(pen_down, duration),
        pen_up_s=max(duration - pen_down, 0.0),
        strokes=len(runs),
        lifts=max(len(runs) - 1, 0),
        pen_down_length_m=float(step[step_down].sum()),
        pen_up_length_m=float(step[~step_down].sum()),
        max_speed_mps=float(speed.max()) if n else 0.0,
        max_pen_down_speed_mps=float(speed[down].max()) if down.any() else 0.0,
        max_accel_mps2=float(np.linalg.norm(ref.acc, axis=1).max()) if n else 0.0,
        max_tilt_deg=float(tilt.max()) if n else 0.0,
        max_jerk_mps3=float(np.linalg.norm(np.diff(ref.acc, axis=0), axis=1).max() / dt)
        if n > 1
        else 0.0,
        samples=n,
    )
