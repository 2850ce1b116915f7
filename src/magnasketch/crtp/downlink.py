"""The drone-to-client link of the sim-server: the firmware's CRTP transmit queue and the radio.

A real Crazyradio gets one downlink packet back per radio transaction, so the link carries a
limited number of packets per second (``sim.radio_downlink_pps``); what the firmware wants to send
waits in its CRTP transmit queue (``sim.radio_tx_queue`` packets, ``CRTP_TX_QUEUE_SIZE``). The log
task does not wait for room: a log packet that finds the queue full is dropped (counted in
:attr:`Downlink.log_dropped`); every other reply always queues. A sender thread empties the queue
at the link's rate. With a rate of 0 packets go out at once (no limit, nothing dropped).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

Address = tuple[str, int] | None

CATCH_UP_SLOTS = 2
"""Slots the sender may fall behind (a late wake-up) and make up for with back-to-back packets."""


class Downlink:
    """Transmit queue and rate-limited sender; ``out(packet, address)`` puts a packet on the wire."""

    def __init__(self, pps: float, capacity: int, out: Callable[[bytes, Address], None]) -> None:
        self.pps = float(pps)
        self.capacity = max(1, int(capacity))
        self.out = out
        self.log_dropped = 0
        self.sent = 0
        self._q: deque[tuple[bytes, Address]] = deque()
        self._cv = threading.Condition()
        self._running = False
        self._thread: threading.Thread | None = None

    @property
    def limited(self) -> bool:
        """True when the link has a packet rate (and so a queue)."""
        return self.pps > 0

    def __len__(self) -> int:
        with self._cv:
            return len(self._q)

    def put(self, pkt: bytes, addr: Address, log: bool = False) -> bool:
        """Queue a packet; a log packet is dropped (False) when the queue is full."""
        if not self.limited:
            self.out(pkt, addr)
            self.sent += 1
            return True
        with self._cv:
            if log and len(self._q) >= self.capacity:
                self.log_dropped += 1
                return False
            self._q.append((pkt, addr))
            self._cv.notify()
        return True

    def start(self) -> None:
        """Start the sender thread (nothing to do without a rate limit)."""
        if not self.limited or self._running:
            return
        self._running = True
        self._thread = threading.Thread(target=self._run, name="crtp-tx", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the sender; packets still queued are lost."""
        with self._cv:
            self._running = False
            self._cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def _run(self) -> None:
        period = 1.0 / self.pps
        next_t = time.monotonic()
        while True:
            with self._cv:
                while self._running and not self._q:
                    self._cv.wait(0.05)
                if not self._running:
                    return
            now = time.monotonic()
            next_t = max(next_t, now - CATCH_UP_SLOTS * period)
            if next_t > now:
                time.sleep(next_t - now)
            with self._cv:
                if not self._running:
                    return
                pkt, addr = self._q.popleft()
            self.out(pkt, addr)
            self.sent += 1
            next_t += period
