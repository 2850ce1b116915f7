"""The radio between the host and the drone: what a setpoint looks like after the trip.

:func:`quantize_full_state` is cflib's ``send_full_state_setpoint`` encoding as the firmware decodes
it: position, velocity, acceleration as int16 of mm, mm/s, mm/s^2 and body rates as int16 of
mrad/s (truncated toward zero, clipped to +-32.767), the quaternion through the 32-bit
smallest-three compression. :class:`Radio` delays commands by ``sim.radio_latency_s`` plus a
uniform jitter up to ``sim.radio_jitter_s`` (keeping their order) and loses streamed setpoints with
probability ``sim.radio_loss``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np

from magnasketch.config.sim import SimConfig


def quantize_full_state(
    pos: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    quat_xyzw: np.ndarray,
    rates_radps: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What the firmware decodes from cflib's ``send_full_state_setpoint`` for these values."""

    def q16(v: np.ndarray) -> np.ndarray:
        mm = np.trunc(np.asarray(v, float) * 1000.0)
        return np.clip(mm, -32767, 32767) / 1000.0

    return q16(pos), q16(vel), q16(acc), _quat_roundtrip(quat_xyzw), q16(rates_radps)


def _quat_roundtrip(q: np.ndarray) -> np.ndarray:
    """Smallest-three quaternion compression (9 bits + sign per component), then decompression."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q)
    i = int(np.argmax(np.abs(q)))
    if q[i] < 0:
        q = -q
    out = np.zeros(4)
    s = 0.0
    for j in range(4):
        if j == i:
            continue
        mag = min(int(abs(q[j]) * math.sqrt(2.0) * 511 + 0.5), 511)
        out[j] = math.copysign(mag / 511 / math.sqrt(2.0), q[j])
        s += out[j] ** 2
    out[i] = math.sqrt(max(0.0, 1.0 - s))
    return out


class Radio:
    """Commands in flight: each is a callable applied when it arrives (at a firmware frame)."""

    def __init__(self, cfg: SimConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self._queue: deque[tuple[float, Callable[[], object]]] = deque()

    def send(self, t: float, fn: Callable[[], object], streamed: bool = False) -> None:
        """Send at time ``t`` (s); streamed setpoints may be lost."""
        sc = self.cfg
        if streamed and sc.radio_loss > 0 and self.rng.random() < sc.radio_loss:
            return
        delay = sc.radio_latency_s
        if sc.radio_jitter_s > 0:
            delay += self.rng.uniform(0, sc.radio_jitter_s)
        if delay <= 0 and not self._queue:
            fn()
            return
        arrive = t + delay
        if self._queue and arrive < self._queue[-1][0]:
            arrive = self._queue[-1][0]  # the link keeps packet order
        self._queue.append((arrive, fn))

    def deliver(self, t: float) -> None:
        """Apply everything that has arrived by ``t``."""
        while self._queue and self._queue[0][0] <= t + 1e-12:
            self._queue.popleft()[1]()
