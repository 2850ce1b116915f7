"""Pieces of a reference in continuous time, and sampling a chain of them every dt.

Every segment starts and ends at rest (except the paper's profiles, which start and stop at full
speed as the paper did), so chaining them keeps position and velocity continuous.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from magnasketch.planning.path import Path
from magnasketch.planning.profile import SpeedProfile

# Segment kinds, also used by tests to tell ramps from pen-up travel.
HOLD, LOWER, DWELL, STROKE, LIFT, TRANSIT = "hold", "lower", "dwell", "stroke", "lift", "transit"


@dataclass(frozen=True)
class Motion:
    """Travel along ``path`` with the timing of ``profile``."""

    kind: str
    path: Path
    profile: SpeedProfile
    pen: int
    stroke: int = -1
    parts: tuple[tuple[str, float, float], ...] = ()  # (kind, s_start, s_end) sub-spans

    @property
    def duration(self) -> float:
        return self.profile.duration

    def part_spans(self) -> list[tuple[str, float, float]]:
        """(kind, t_start, t_end) of each part, or of the whole motion (local time, s)."""
        if not self.parts:
            return [(self.kind, 0.0, self.duration)]
        prof = self.profile
        return [
            (k, float(np.interp(a, prof.s, prof.t)), float(np.interp(b, prof.s, prof.t)))
            for k, a, b in self.parts
        ]

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), velocity (m/s), acceleration (m/s^2) at local times ``tau`` (s)."""
        s, v, a_t = self.profile.at(tau)
        pos, tan, kn = self.path.evaluate(s)
        vel = v[:, None] * tan
        acc = a_t[:, None] * tan + (v * v)[:, None] * kn
        return pos, vel, acc


@dataclass(frozen=True)
class Hold:
    """Stay at ``pos`` for ``duration`` s."""

    kind: str
    pos: np.ndarray
    duration: float
    pen: int
    stroke: int = -1

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(tau)
        return np.tile(self.pos, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))


@dataclass(frozen=True)
class Timed:
    """Positions interpolated from a time table ``t`` (s, from 0) and ``points`` (m); velocity and
    acceleration are filled in later by finite differences of the sampled positions."""

    kind: str
    t: np.ndarray
    points: np.ndarray
    pen: int
    stroke: int = -1
    analytic: bool = field(default=False, init=False)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pos = np.column_stack([np.interp(tau, self.t, self.points[:, k]) for k in range(3)])
        n = len(tau)
        return pos, np.full((n, 3), np.nan), np.full((n, 3), np.nan)


Segment = Motion | Hold | Timed


@dataclass(frozen=True)
class Sampled:
    """The chain sampled every dt: arrays with one row per sample, and each segment's time span."""

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    pen: np.ndarray
    spans: list[tuple[str, float, float, int]]


def sample_chain(segments: list[Segment], dt: float) -> Sampled:
    """Sample the segments, played one after another, at ``t = k dt`` up to the end (inclusive).

    Each segment is padded to a whole number of samples by holding its end state.

    Samples a finite-difference velocity/acceleration where a segment has none (NaN).
    """
    # Each segment is padded to a whole number of samples (holding its end state), so every
    # segment's first and last states, e.g. a stroke's exact end point, are sampled.
    durations = np.array([np.ceil(seg.duration / dt - 1e-9) * dt for seg in segments])
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    total = float(starts[-1])
    n = int(np.ceil(total / dt - 1e-9)) + 1
    t = np.arange(n) * dt
    pos = np.zeros((n, 3))
    vel = np.zeros((n, 3))
    acc = np.zeros((n, 3))
    pen = np.zeros(n)
    idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(segments) - 1)
    for j, seg in enumerate(segments):
        rows = np.nonzero(idx == j)[0]
        if len(rows) == 0:
            continue
        p, v, a = seg.evaluate(t[rows] - starts[j])
        pos[rows], vel[rows], acc[rows] = p, v, a
        pen[rows] = seg.pen
    # A sample on a boundary is in both segments: the stylus is down there if either says so
    # (the last point of a stroke, the first of a dwell).
    for j in range(1, len(segments)):
        k = int(round(starts[j] / dt))
        if k < n:
            pen[k] = max(segments[j - 1].pen, segments[j].pen)
    if np.isnan(vel).any():
        vel = np.gradient(pos, dt, axis=0)
        acc = np.gradient(vel, dt, axis=0)
        vel[0] = vel[-1] = 0.0
        acc[0] = acc[-1] = 0.0
    spans = []
    for j, seg in enumerate(segments):
        if isinstance(seg, Motion) and seg.parts:
            t0 = float(starts[j])
            spans += [(k, t0 + a, t0 + b, seg.stroke) for k, a, b in seg.part_spans()]
        else:
            spans.append((seg.kind, float(starts[j]), float(starts[j + 1]), seg.stroke))
    return Sampled(t=t, pos=pos, vel=vel, acc=acc, pen=pen, spans=spans)
