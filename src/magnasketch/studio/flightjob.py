"""Checks and flight: the ``magnasketch fly`` command itself, run as a child process.

The pre-flight checks are ``fly --dry-run`` (every static and live check ``fly`` makes, nothing
armed); the flight is ``fly`` into a numbered flight folder, so its files are the CLI's. LAND sends
the child SIGINT, which is Ctrl-C to ``fly``: in the air it asks the flight sequence to abort (lift
the stylus, the drone's own landing), on the ground it stops before take-off. The child has its own
interpreter and session: a busy or reloaded page, or a busy server, cannot delay the flight loop,
and LAND only needs the server to deliver one signal.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text
from magnasketch.studio.jobs import Events
from magnasketch.studio.telemetry import LogTail

CHECKS_VALID_S = 600.0
"""A flight needs checks passed for the same drawing and drone this recently (s)."""
TELEMETRY_PERIOD_S = 0.05
"""How often the flight's log is read for the page (20 Hz)."""


RESEND_AFTER_S = 3.0
"""A LAND pressed again this long after the first, with the log still in a phase that aborts,
sends the signal again (harmless in the air: the abort is already asked for)."""
ABORTING = ("idle", "takeoff", "goto", "descend", "hold", "draw")
"""Phases in which Ctrl-C to ``fly`` stops the flight (sequence.MONITORED, and idle)."""
MAGNASKETCH = [sys.executable, "-c", "import signal, runpy; "
               "signal.signal(signal.SIGINT, signal.default_int_handler); "
               "runpy.run_module('magnasketch', run_name='__main__', alter_sys=True)"]  # fmt: skip
"""``python -m magnasketch`` with Ctrl-C armed from its first line: a studio started where SIGINT
is ignored (a background job of a script) must not pass that on to the flight it starts."""


def _fly_args(setpoints: Path, uri: str, settings: Path, preset: str | None) -> list[str]:
    args = [*MAGNASKETCH, "fly", str(setpoints), "--uri", uri, "-c", str(settings)]
    return args + (["--preset", preset] if preset else [])


def check_uri(uri: str) -> str:
    """``uri`` if it names a drone ``fly`` can use (sim://, radio://, usb://, udp://), else
    UserError."""
    if not isinstance(uri, str) or not uri or len(uri) > 100 or not uri.isprintable():
        raise UserError("pick a drone: a URI like radio://0/80/2M/E7E7E7E7E7 or udp://127.0.0.1:19850")
    if not uri.startswith(("sim://", "radio://", "usb://", "udp://")) or any(c in uri for c in " ;&|"):
        raise UserError(f"{uri[:40]!r} is not a Crazyflie URI: use radio://, usb://, udp:// or sim://")
    return uri


class Flight:
    """The checks and at most one flight at a time; :meth:`land` works whatever else happens."""

    def __init__(self, events: Events, preset: str | None) -> None:
        self.events = events
        self.preset = preset
        self._lock = threading.Lock()
        self._passed: dict[tuple[str, str], float] = {}
        self._proc: subprocess.Popen[bytes] | None = None
        self._land_sent = False
        self._land_sent_at = 0.0
        self.current: dict[str, Any] | None = None
        self.mode = "idle"
        """The flight's phase in its latest log row (:data:`magnasketch.flightlog.MODES`)."""

    @property
    def flying(self) -> bool:
        """True while a ``fly`` child is alive."""
        return self._proc is not None and self._proc.poll() is None

    def checks(self, drawing_id: str, folder: Path, uri: str, timeout_s: float = 120) -> dict:
        """Run ``fly --dry-run`` for the drawing's setpoints on ``uri`` (blocking; call from a
        worker thread): ``{"ok", "lines"}``, remembered for :meth:`start`."""
        setpoints = folder / "setpoints.csv"
        if not setpoints.is_file():
            raise UserError("rehearse the drawing first: it learns the setpoints that fly")
        if self.flying:
            raise UserError("a flight is in progress")
        self.events.emit("checks-start", drawing=drawing_id, uri=uri)
        args = [*_fly_args(setpoints, uri, folder / "settings.toml", self.preset), "--dry-run"]
        try:
            r = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s,
                               env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
            lines = [ln.strip() for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
            ok = r.returncode == 0
        except subprocess.TimeoutExpired:
            lines, ok = [f"error: the checks took more than {timeout_s:.0f} s: is the drone on?"], False
        lines = [ln for ln in lines if not ln.startswith("warning: ") or ok]
        if ok:
            self._passed[(drawing_id, uri)] = time.monotonic()
        else:
            self._passed.pop((drawing_id, uri), None)
        atomic_write_text(folder / "checks.txt", "\n".join(lines) + "\n")
        res = {"ok": ok, "lines": lines, "uri": uri}
        self.events.emit("checks-done", drawing=drawing_id, **res)
        return res

    def start(self, drawing_id: str, folder: Path, flight_dir: Callable[[], tuple[int, Path]],
              uri: str, refine_flights: int = 0) -> dict:  # fmt: skip
        """Start ``fly`` for the drawing on ``uri`` into ``flight_dir()`` (a new numbered folder,
        made once the flight is allowed: (number, path)) or, with
        ``refine_flights``, ``refine`` that many flights (its ``refine/flight_K/`` folders,
        the best setpoints written back); refuses unless the checks passed lately and nothing
        else flies."""
        with self._lock:
            if self.flying:
                raise UserError("a flight is in progress: LAND it first")
            t = self._passed.get((drawing_id, uri))
            if t is None or time.monotonic() - t > CHECKS_VALID_S:
                raise UserError("run the pre-flight checks for this drawing and drone first")
            del self._passed[(drawing_id, uri)]  # one flight per check
            number, out = flight_dir()
            args = [*_fly_args(folder / "setpoints.csv", uri, folder / "settings.toml",
                               self.preset), "-o", str(out)]  # fmt: skip
            if refine_flights:
                args = [*MAGNASKETCH, "refine", str(folder), "--uri", uri,
                        "--flights", str(refine_flights), "--yes", "-c",
                        str(folder / "settings.toml"), *(["--preset", self.preset]
                                                         if self.preset else [])]  # fmt: skip
            self._proc = subprocess.Popen(
                args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
                env={**os.environ, "PYTHONUNBUFFERED": "1"},
            )  # fmt: skip
            self._land_sent = False
            self.mode = "idle"
            self.current = {"drawing": drawing_id, "flight": number, "uri": uri,
                            "pid": self._proc.pid, "status": "flying",
                            "refine": refine_flights}  # fmt: skip
        self.events.emit("flight-start", **self.current)
        follow = folder / "refine" if refine_flights else None
        threading.Thread(target=self._relay, args=(self._proc, out, dict(self.current), follow),
                         name="studio-flight", daemon=True).start()  # fmt: skip
        return dict(self.current)

    def land(self) -> str:
        """LAND: Ctrl-C to the flying ``fly``. Once; again only if the log still shows a phase
        that aborts :data:`RESEND_AFTER_S` later; never after the drone has landed, when ``fly``
        restores the drone's parameters. Returns what was done, for the page."""
        proc = self._proc
        if proc is None or proc.poll() is not None:
            return "nothing is flying"
        if self.mode == "landed":  # Ctrl-C now would only interrupt putting the parameters back
            return "the drone has landed; fly is putting its parameters back"
        now = time.monotonic()
        if self._land_sent and (now - self._land_sent_at < RESEND_AFTER_S
                                or self.mode not in ABORTING):  # fmt: skip
            return "landing already requested"
        try:
            os.kill(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            return "nothing is flying"
        self._land_sent, self._land_sent_at = True, now
        self.events.emit("land-sent", pid=proc.pid)
        return "LAND sent: the stylus lifts and the drone lands"

    def _relay(self, proc: subprocess.Popen[bytes], out: Path, info: dict[str, Any],
               follow: Path | None) -> None:  # fmt: skip
        """Relay the child's lines and its log's telemetry until it ends (``follow``: refine's
        folder, whose newest ``flight_K/log.csv`` is the flight in the air)."""
        tail = LogTail(out / "log.csv")
        lines: list[str] = []

        def read_output() -> None:
            assert proc.stdout is not None
            for raw in proc.stdout:
                text = raw.decode("utf-8", "replace").rstrip()
                if text:
                    lines.append(text)
                    self.events.emit("flight-line", flight=info["flight"], text=text)

        reader = threading.Thread(target=read_output, daemon=True)
        reader.start()
        while proc.poll() is None:
            if follow is not None:
                newest = _newest_flight(follow)
                if newest is not None and newest != tail.path:
                    tail = LogTail(newest)
            tel = tail.poll()
            if tel is not None:
                self.mode = tel["mode"]
                self.events.emit("telemetry", flight=info["flight"], run=tail.path.parent.name,
                                 **tel)  # fmt: skip
            time.sleep(TELEMETRY_PERIOD_S)
        reader.join(timeout=5)
        tel = tail.poll()
        if tel is not None:
            self.events.emit("telemetry", flight=info["flight"], run=tail.path.parent.name,
                             **tel)  # fmt: skip
        atomic_write_text(out / "output.txt", "\n".join(lines) + "\n")
        summary = _summary(out) if follow is None else _refine_summary(proc.returncode)
        info.update(status=summary.get("status") or f"exit code {proc.returncode}",
                    reason=summary.get("reason", ""), exit_code=proc.returncode,
                    land_sent=self._land_sent)  # fmt: skip
        self.current = info
        self.events.emit("flight-done", **info)

    def close(self, wait_s: float = 120) -> None:
        """On shutdown: LAND a flight still in progress and wait for ``fly`` to end."""
        proc = self._proc
        if proc is not None and proc.poll() is None:
            self.land()
            try:
                proc.wait(timeout=wait_s)
            except subprocess.TimeoutExpired:
                pass


def _newest_flight(refine_dir: Path) -> Path | None:
    """The log of refine's newest flight folder (``flight_K``), if any."""
    try:
        ks = [int(p.name[7:]) for p in refine_dir.glob("flight_*") if p.name[7:].isdigit()]
    except OSError:
        return None
    return refine_dir / f"flight_{max(ks)}" / "log.csv" if ks else None


def _refine_summary(code: int | None) -> dict[str, Any]:
    """How a refine run ended, from its exit code (it prints the details)."""
    if code == 0:
        return {"status": "refined", "reason": "the best setpoints were written back"}
    if code == 130:
        return {"status": "aborted", "reason": "LAND: landed, the best setpoints so far kept"}
    return {"status": f"exit code {code}", "reason": "see the lines above"}


def _summary(out: Path) -> dict[str, Any]:
    try:
        d = json.loads((out / "flight.json").read_text())
    except (OSError, ValueError):
        return {}
    return d if isinstance(d, dict) else {}


def scan(timeout_s: float = 10) -> list[str]:
    """Crazyflies cflib finds (radio, USB, and virtual ones on udp://127.0.0.1:19850-19859),
    scanned in a child process (a missing radio must not hang the server)."""
    code = ("import cflib.crtp as c; c.init_drivers(enable_debug_driver=False); "
            "print('\\n'.join(i[0] for i in c.scan_interfaces()))")  # fmt: skip
    try:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=timeout_s)  # fmt: skip
    except subprocess.TimeoutExpired:
        return []
    return [ln.strip() for ln in r.stdout.splitlines() if "://" in ln]
