"""Write the flight log from a background thread, so disk stalls (fsync) never delay a setpoint.

Rows are queued by the flight loop and written by :class:`magnasketch.flightlog.FlightLogWriter`
(flushed row by row, fsync every 50 rows) in order; :meth:`ThreadedLogWriter.close` drains the
queue, so nothing written before a fault is lost.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Sequence
from pathlib import Path

from magnasketch.flightlog import FlightLogWriter


class ThreadedLogWriter:
    """Same ``write`` / ``close`` as FlightLogWriter; the file work happens on another thread."""

    def __init__(self, path: str | Path) -> None:
        self._w = FlightLogWriter(path)
        self._q: queue.SimpleQueue[Sequence[float] | None] = queue.SimpleQueue()
        self._error: BaseException | None = None
        self._th = threading.Thread(target=self._run, name="flight-log", daemon=True)
        self._th.start()

    def _run(self) -> None:
        while True:
            row = self._q.get()
            if row is None:
                break
            try:
                self._w.write(row)
            except BaseException as e:  # noqa: BLE001 - reported by the next write()/close()
                self._error = e
        self._w.close()

    def write(self, row: Sequence[float]) -> None:
        """Queue one row (raises if an earlier row could not be written)."""
        if self._error is not None:
            raise self._error
        self._q.put(list(row))

    def close(self) -> None:
        """Write everything queued, flush and close (safe to call twice)."""
        if self._th.is_alive():
            self._q.put(None)
            self._th.join()
        if self._error is not None:
            raise self._error
