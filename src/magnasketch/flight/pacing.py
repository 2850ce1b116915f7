"""Setpoint pacing: a deadline-paced wall-clock timer and the jitter statistics of a stream."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PacingStats:
    """Intervals between consecutive setpoints (ms): median, p99, max, and how many."""

    n: int
    median_ms: float
    p99_ms: float
    max_ms: float

    def line(self) -> str:
        """One human-readable line."""
        return (
            f"setpoint interval over {self.n} setpoints: median {self.median_ms:.2f} ms, "
            f"p99 {self.p99_ms:.2f} ms, max {self.max_ms:.2f} ms"
        )


def pacing_stats(send_times_s: np.ndarray) -> PacingStats | None:
    """Statistics of the intervals between send times (s); None for fewer than two sends."""
    t = np.asarray(send_times_s, float)
    if len(t) < 2:
        return None
    d = np.diff(t) * 1000.0
    return PacingStats(
        n=len(t),
        median_ms=float(np.median(d)),
        p99_ms=float(np.percentile(d, 99)),
        max_ms=float(d.max()),
    )


def sleep_until(deadline_s: float, clock=time.monotonic) -> None:  # noqa: ANN001
    """Sleep (no busy wait) until ``clock() >= deadline_s``; returns at once if already past."""
    while True:
        left = deadline_s - clock()
        if left <= 0:
            return
        # time.sleep may return a little early on some systems: loop on what is left
        time.sleep(left)
