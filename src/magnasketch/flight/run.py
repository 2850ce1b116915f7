"""``magnasketch fly`` as a library call: pick a backend from a URI, fly, write the run folder.

Run folder: ``log.csv`` (flushed as it is written), ``flight.json`` (how it ended, pacing, events),
and, where they can be made, ``ink.png`` (virtual drone in-process) and ``metrics.json``. The metrics
compare the ink with the drawing's strokes (``strokes.svg``, :func:`intended_strokes`); without
them, with the trajectory's pen-down path, and ``metrics.json`` says which (``scored_against``).
"""

from __future__ import annotations

import json
import math
import signal
import threading
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.board import BoardPose
from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text
from magnasketch.flight.backend import Backend, Telemetry
from magnasketch.flight.preflight import ParamPlan, needs_arming, supervisor_problem, wait_estimator
from magnasketch.flight.safety import FlightPlan, check_start, check_trajectory
from magnasketch.flight.sequence import FlightResult, FlightSequence
from magnasketch.trajectory import Trajectory


def make_backend(
    uri: str,
    cfg: Config,
    board: BoardPose,
    *,
    seed: int = 0,
    start_xy: tuple[float, float] = (0.0, 0.0),
    vehicle_kwargs: dict[str, Any] | None = None,
) -> Backend:
    """``sim://`` (in-process virtual Crazyflie), else a cflib link (radio/usb/udp).
    ``vehicle_kwargs`` reach the virtual drone (e.g. ``truth=`` a perturbed model,
    ``board_offset_m=``), for robustness studies."""
    if uri.startswith("sim://"):
        from magnasketch.flight.simbackend import SimBackend, make_vehicle

        v = make_vehicle(cfg, seed=seed, controller=cfg.flight.controller,
                         noise=cfg.sim.noise, start_xy=start_xy, **(vehicle_kwargs or {}))  # fmt: skip
        return SimBackend(v, board)
    from magnasketch.flight.crazyflie import CflibBackend

    return CflibBackend(uri, cfg, board)


def run_with_ctrl_c(seq: FlightSequence, out: Path) -> FlightResult:
    """Run ``seq``; a Ctrl-C (SIGINT, on the main thread) in the air makes the drone lift and
    land, on the ground it stops at once (KeyboardInterrupt). ``out``/flight.json is written
    however the run ends."""
    old = None
    if threading.current_thread() is threading.main_thread():

        def on_sigint(signum: int, frame: Any) -> None:
            if not seq.airborne:  # on the ground: stop right away (connecting, checks)
                raise KeyboardInterrupt
            seq.request_abort("interrupted (Ctrl-C)")

        old = signal.signal(signal.SIGINT, on_sigint)
    try:
        return seq.run()
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
        _write_summary(out, seq.result)


def telemetry_tick(backend: Backend, cfg: Config, no_link: str) -> Callable[[], Telemetry]:
    """A tick for the estimator wait on the ground: 10 ms on, the newest telemetry (NaN position
    while none has come); UserError ``no_link`` once none came within ``flight.link_timeout_s``."""
    t_first = backend.clock() + cfg.flight.link_timeout_s

    def tick() -> Telemetry:
        backend.sleep_until(backend.clock() + 0.01)
        tel = backend.telemetry()
        if tel is None and backend.clock() > t_first:
            raise UserError(no_link)
        return tel if tel is not None else Telemetry(t_s=0.0, pos=np.full(3, np.nan))

    return tick


def live_checks(backend: Backend, cfg: Config, timeout_s: float | None = None) -> list[str]:
    """Connect; read the parameters the flight would set; reset the estimator and wait for the
    position fix; check the battery, the start position and the supervisor. Nothing is written
    but the estimator reset, nothing arms. Returns the lines to print."""
    import dataclasses

    if timeout_s is not None:
        cfg = dataclasses.replace(
            cfg, flight=dataclasses.replace(cfg.flight, estimator_timeout_s=timeout_s)
        )
    backend.connect()
    try:
        params = ParamPlan.for_flight(cfg, cfg.flight.controller)
        params.read(backend, cfg)
        lines = params.lines()

        tick = telemetry_tick(backend, cfg, "no telemetry from the drone: check the link")
        tel = wait_estimator(backend, cfg, tick)
        start_w = backend.board.pos_to_world(tel.pos)
        check_start(start_w, tel.vbat, cfg)
        bits = backend.supervisor_info()
        if bits is None:
            sup = "supervisor: not reported by this firmware"
        else:
            why = supervisor_problem(bits)
            if why:
                raise UserError(f"not ready to fly: {why}")
            sup = f"supervisor: 0x{bits:04x}, " + (
                "would arm before take-off" if needs_arming(bits) else "ready (armed or auto-arm)"
            )
        fix = f"max position variance {float(np.max(tel.var)):.1e} m^2"
        if np.isfinite(tel.lh_active):
            fix += f", Lighthouse base stations 0b{int(tel.lh_active):b}"
        return [
            *lines,
            f"battery {tel.vbat:.2f} V, estimator converged ({fix})",
            sup,
            "drone at ({:+.3f}, {:+.3f}, {:+.3f}) m (world)".format(*start_w),
        ]
    finally:
        backend.close()


def intended_strokes(
    setpoints: Path, given: Path | None = None
) -> tuple[list[np.ndarray] | None, Path | None]:
    """The drawing's strokes to score a flight of ``setpoints`` against: ``given`` (a strokes.svg;
    UserError if it is missing), else the ``strokes.svg`` beside the setpoints file (as ``draw``
    leaves them), else none (None, None). Returns the (N, 2) board-frame strokes (m) and their
    file."""
    from magnasketch.drawing import read_strokes_svg

    if given is not None and not given.is_file():
        raise UserError(f"--strokes {given}: no such file; give the drawing's strokes.svg")
    path = given if given is not None else setpoints.parent / "strokes.svg"
    if not path.is_file():
        return None, None
    return [np.asarray(s, float) for s in read_strokes_svg(path).strokes], path


def plan_flight(traj: Trajectory, cfg: Config, board: BoardPose) -> FlightPlan:
    """The static checks and plan (no drone needed)."""
    return check_trajectory(traj, cfg, board)


def fly(
    traj: Trajectory,
    backend: Backend,
    cfg: Config,
    out_dir: str | Path,
    *,
    strokes: list[np.ndarray] | None = None,
    **sequence_kw: Any,
) -> FlightResult:
    """Fly ``traj`` and write the run folder. Ctrl-C (SIGINT) makes the drone lift off and land.
    ``strokes``: the intended drawing for the metrics (default: the trajectory's pen-down part);
    ``sequence_kw``: :class:`FlightSequence`'s keywords (``controller``, ``on_event``, ``online``:
    an :class:`~magnasketch.flight.online.OnlineCorrection` for the drawing rows)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seq = FlightSequence(backend, traj, cfg, out / "log.csv", **sequence_kw)
    result = run_with_ctrl_c(seq, out)
    backend.write_ink(out / "ink.png", out / "log.csv")
    write_metrics(out, traj, strokes, status=result.status)
    return result


def _write_summary(out: Path, r: FlightResult) -> None:
    d = {
        "status": r.status,
        "reason": r.reason,
        "rows": r.rows,
        "skipped_setpoints": r.skipped_setpoints,
        "log_packets_dropped": r.log_packets_dropped,
        "parameters_set": r.params,
        "pacing": asdict(r.pacing) if r.pacing else None,
        "plan": asdict(r.plan) if r.plan else None,
        "events": [{"t_s": round(t, 3), "event": e} for t, e in r.events],
    }
    atomic_write_text(out / "flight.json", json.dumps(d, indent=2, default=json_default) + "\n")


def json_default(o: Any) -> Any:
    """For json.dumps: numpy scalars as Python numbers, non-finite floats as null, else str."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


def write_metrics(
    out: Path, traj: Trajectory, strokes: list[np.ndarray] | None, status: str = "ok"
) -> None:
    """metrics.json from the log, against ``strokes`` (the drawing's, board frame, m) or, without
    them, the trajectory's pen-down path; the key ``scored_against`` says which."""
    from magnasketch.flightlog import read_flight_log
    from magnasketch.results.metrics import compute_metrics, strokes_from_trajectory

    log = read_flight_log(out / "log.csv")
    against = "trajectory" if strokes is None else "strokes"
    if strokes is None:
        strokes = strokes_from_trajectory(traj.pos)
    try:
        m = compute_metrics(log, strokes, status="ok" if status == "landed" else status)
    except Exception as e:  # noqa: BLE001 - metrics must not hide a flight's outcome
        m = {"error": f"metrics failed: {e}"}
    m["scored_against"] = against
    atomic_write_text(out / "metrics.json", json.dumps(m, indent=2, default=json_default) + "\n")
