"""The radio between the host and the drone: what a setpoint looks like after the trip.

:func:`quantize_full_state` (defined in :mod:`magnasketch.crtp.codec`, re-exported here) is cflib's
``send_full_state_setpoint`` encoding as the firmware decodes it: position, velocity, acceleration
as int16 of mm, mm/s, mm/s^2 and body rates as int16 of mrad/s (truncated toward zero, clipped to
the int16 range), the quaternion through the 32-bit smallest-three compression. :class:`Radio`
delays commands by ``sim.radio_latency_s`` plus a uniform jitter up to ``sim.radio_jitter_s``
(keeping their order) and loses streamed setpoints with probability ``sim.radio_loss``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from magnasketch.config.sim import SimConfig
from magnasketch.crtp.codec import quantize_full_state

__all__ = ["Radio", "quantize_full_state"]


class Radio:
    """Commands in flight: each is a callable applied when it arrives (at a firmware frame)."""

    def __init__(self, cfg: SimConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self._queue: deque[tuple[float, Callable[[], object]]] = deque()

    def send(self, t: float, fn: Callable[[], object], streamed: bool = False) -> None:
        """Send at time ``t`` (s); streamed setpoints may be lost."""
        cfg = self.cfg
        if streamed and cfg.radio_loss > 0 and self.rng.random() < cfg.radio_loss:
            return
        delay = cfg.radio_latency_s
        if cfg.radio_jitter_s > 0:
            delay += self.rng.uniform(0, cfg.radio_jitter_s)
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
