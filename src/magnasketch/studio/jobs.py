"""The studio's work, each piece outside the server's event loop and its interpreter:

- previews in one warm worker process (:func:`magnasketch.studio.preview.make_preview`);
- a rehearsal: ``run_draw`` (the library call behind ``magnasketch draw``) in its own process on
  the simulator, its lines and progress relayed as events;
- the flight (:mod:`magnasketch.studio.flightjob`).

:class:`Events` is the numbered list of what happened, which the page follows over SSE and
re-reads from the start after a reload.
"""

from __future__ import annotations

import multiprocessing as mp
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from magnasketch.errors import UserError
from magnasketch.studio.inputs import Choice

_CTX = mp.get_context("spawn")  # no fork of a threaded server


class Events:
    """Numbered events (``{"id", "kind", ...}``), the last ``keep`` kept; thread-safe."""

    def __init__(self, keep: int = 20000) -> None:
        self._lock = threading.Lock()
        self._items: deque[dict[str, Any]] = deque(maxlen=keep)
        self._next = 1
        self.listener: Callable[[dict[str, Any]], None] | None = None
        """Called with every event (outside the lock), e.g. to log it."""

    def emit(self, kind: str, **data: Any) -> dict[str, Any]:
        """Append one event and tell the listener."""
        with self._lock:
            ev = {"id": self._next, "kind": kind, "time": time.time(), **data}
            self._next += 1
            self._items.append(ev)
        if self.listener is not None:
            self.listener(ev)
        return ev

    def since(self, last_id: int) -> list[dict[str, Any]]:
        """The events after ``last_id``, oldest first."""
        with self._lock:
            return [e for e in self._items if e["id"] > last_id]


class Previewer:
    """One warm worker process making previews, so a slow input never blocks the server."""

    def __init__(self) -> None:
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=_CTX)

    def submit(self, choice: Choice, folder: Path) -> Future:
        """Start a preview of ``choice`` into ``folder``; the future gives the page's dict."""
        from magnasketch.studio.preview import make_preview

        return self._pool.submit(make_preview, choice, folder)

    def run(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Run ``fn(*args)`` (a picklable library call) in the worker."""
        return self._pool.submit(fn, *args)

    def close(self) -> None:
        """Stop the worker."""
        self._pool.shutdown(wait=False, cancel_futures=True)


def _rehearse_child(choice: Choice, folder: Path, seed: int, q: Any) -> None:
    """In the rehearsal process: ``run_draw`` on ``sim://``, reporting through ``q``."""
    try:
        from magnasketch.pipeline import run_draw

        last = [0.0]

        @contextmanager
        def progress(stage: str, total: int) -> Iterator[Callable[[int, int], None]]:
            q.put(("progress", {"stage": stage, "done": 0, "total": total}))

            def advance(done: int, total_: int) -> None:
                now = time.monotonic()
                if now - last[0] > 0.2 or done >= total_:
                    last[0] = now
                    q.put(("progress", {"stage": stage, "done": done, "total": total_}))

            yield advance

        cfg = choice.config(folder / "settings.toml")
        res = run_draw(choice.spec, folder, cfg, uri="sim://", seed=seed,
                       say=lambda s: q.put(("line", {"text": s})), progress=progress)  # fmt: skip
        q.put(("done", {"result": run_numbers(folder, res.metrics, res.notes, cfg)}))
    except UserError as e:
        q.put(("error", {"message": " ".join(str(e).split())}))
    except Exception as e:  # noqa: BLE001 - one line to the page, never a silent death
        q.put(("error", {"message": f"the rehearsal failed: {e!r}"}))


def run_numbers(folder: Path, metrics: dict[str, Any], notes: list[str], cfg: Any) -> dict[str, Any]:
    """What report.html states about the run in ``folder`` (verdict, warnings, labelled rows),
    by the report's own :func:`~magnasketch.results.report_numbers.report_numbers`."""
    from magnasketch.flightlog import read_flight_log
    from magnasketch.results.report import log_metrics
    from magnasketch.results.report_numbers import report_numbers

    log = folder / "log.csv"
    from_log = log_metrics(read_flight_log(log), cfg.results) if log.is_file() else None
    nums = report_numbers(metrics, from_log, notes, u_max=cfg.model.u_max)
    return {
        "verdict": nums.verdict,
        "warnings": nums.warnings,
        "tables": [["Ink against the strokes", nums.ink], ["The drawing's shape", nums.aligned],
                   ["Body against its setpoints", nums.body], ["Flight", nums.flight]],  # fmt: skip
        "ink_extent_m": metrics.get("ink_extent_m"),
        "status": metrics.get("status"),
    }


class Rehearsal:
    """At most one rehearsal at a time, in its own process; stoppable (it only simulates)."""

    def __init__(self, events: Events) -> None:
        self.events = events
        self._proc: Any = None
        self._lock = threading.Lock()
        self.drawing: str | None = None

    @property
    def running(self) -> bool:
        """True while a rehearsal process is alive."""
        return self._proc is not None and self._proc.is_alive()

    def start(self, drawing_id: str, choice: Choice, folder: Path, seed: int = 0) -> None:
        """Start rehearsing; UserError if one is running."""
        with self._lock:
            if self.running:
                raise UserError("a rehearsal is already running: wait for it or stop it")
            q = _CTX.Queue()
            self._proc = _CTX.Process(target=_rehearse_child, args=(choice, folder, seed, q),
                                      name="magnasketch-rehearsal", daemon=True)  # fmt: skip
            self._proc.start()
            self.drawing = drawing_id
        self.events.emit("rehearse-start", drawing=drawing_id)
        threading.Thread(target=self._relay, args=(self._proc, q, drawing_id), daemon=True).start()

    def _relay(self, proc: Any, q: Any, drawing_id: str) -> None:
        import queue

        while True:
            try:
                kind, data = q.get(timeout=0.5)
            except queue.Empty:
                if not proc.is_alive():
                    code = proc.exitcode
                    self.events.emit("rehearse-error", drawing=drawing_id,
                                     message=f"the rehearsal stopped (exit code {code})")  # fmt: skip
                    return
                continue
            self.events.emit(f"rehearse-{kind}", drawing=drawing_id, **data)
            if kind in ("done", "error"):
                proc.join(timeout=10)
                return

    def stop(self) -> None:
        """End a running rehearsal (nothing real moves in it)."""
        proc = self._proc
        if proc is not None and proc.is_alive():
            proc.terminate()
            proc.join(timeout=5)
