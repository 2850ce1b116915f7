"""``magnasketch refine`` as a library call: fly, measure, learn, keep the best, write back.

Flight 1 flies the setpoints ``draw`` wrote; after each flight its log gives the estimated tip's
error (:mod:`magnasketch.refine.measure`). A flight that landed normally and is better (lower mean
estimated tip error) than the best so far becomes the best, and the next setpoints are the best
ones plus one damped, filtered learning step from its error (:mod:`magnasketch.refine.learn`),
clipped to the bounds (:mod:`magnasketch.refine.bounds`). A flight that is worse, or that landed
early (it left the bound around the drawing, the flight volume, lost its position fix), is not
learned from: the next flight re-learns from the best with half the gain. A Ctrl-C (the drone
lifts and lands, as ``fly`` does), a lost link or a refused wipe ends the refining. In every case
the best setpoints flown are written back to ``OUT/setpoints.csv`` (the file they replace kept as
``setpoints.before-refine.csv``) with the per-flight table ``OUT/refine/summary.csv``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from magnasketch.board import BoardPose
from magnasketch.config import Config
from magnasketch.flight.backend import Backend
from magnasketch.flight.safety import TrackingBound
from magnasketch.flightlog import read_flight_log
from magnasketch.refine.bounds import SetpointBounds
from magnasketch.refine.contact import check_contact, touch_height_m
from magnasketch.refine.folder import DrawOutput, clear_refine_dir, with_command, write_back
from magnasketch.refine.learn import LearningSettings, correction
from magnasketch.refine.measure import Tracking, sample_flight, tip_body_m, tracking
from magnasketch.refine.model import ClosedLoopModel, identify_in_sim
from magnasketch.refine.report import FlightRecord, add_to_metrics, table_lines, write_summary
from magnasketch.trajectory import Trajectory, write_trajectory

CTRL_C = "interrupted (Ctrl-C)"


@dataclass
class RefineResult:
    """How refining went: one record per flight, the best flight (None: none landed), the best
    setpoints (draw's if none was better), whether they were written back, and why it stopped
    early ('' if all flights were flown)."""

    records: list[FlightRecord] = field(default_factory=list)
    best_flight: int | None = None
    best: Trajectory | None = None
    written: bool = False
    stopped: str = ""


@dataclass
class _Best:
    flight: int
    command: np.ndarray
    track: Tracking
    contact_ok: bool = False
    """The flight's stylus contact was as planned: its height is not learned from."""


def refine(
    draw: DrawOutput,
    cfg: Config,
    board: BoardPose,
    backend_for: Callable[[int], Backend],
    *,
    flights: int = 3,
    settings: LearningSettings | None = None,
    model: ClosedLoopModel | None = None,
    confirm: Callable[[int], bool] = lambda k: True,
    say: Callable[[str], None] = print,
) -> RefineResult:
    """Refine ``draw``'s setpoints over ``flights`` flights (see the module doc).

    ``cfg``: the user's configuration (the learning model's simulator, the flight settings);
    ``backend_for(k)``: a fresh backend for flight k (1-based); ``model``: the learning model
    (default: identified in the simulator with ``cfg``); ``confirm(k)``: asked before flight
    k >= 2 (wipe the board), False stops. A KeyboardInterrupt (or any other error) is re-raised
    once the best setpoints and the summary are written."""
    st = settings or LearningSettings()
    if st.noise_sd_m == 0 and cfg.sim.noise == "lighthouse":  # the positioning noise configured
        st = dataclasses.replace(st, noise_sd_m=cfg.sim.lighthouse_jitter_m,
                                 noise_tau_s=cfg.sim.lighthouse_jitter_tau_s)  # fmt: skip
    traj, ref = draw.setpoints, draw.reference
    assert traj.command is not None
    bounds = SetpointBounds(traj, cfg, board, st.max_change_m, _inking(draw))
    bounds.check(traj.command)
    model = model or identify_in_sim(traj, ref, cfg, say=say)
    clear_refine_dir(draw)
    out = RefineResult(best=traj)
    best: _Best | None = None
    cmd, gain = traj.command.copy(), st.gain
    try:
        for k in range(1, flights + 1):
            if k > 1 and not confirm(k):
                out.stopped = f"stopped before flight {k}: the board was not wiped"
                break
            rec, track = _fly_one(
                k, with_command(traj, cmd), draw, cfg, backend_for(k), bounds, st, model, say
            )
            out.records.append(rec)
            better = track is not None and (best is None or track.mean_m < best.track.mean_m)
            if better:
                assert track is not None
                ok = rec.contact is not None and rec.contact.as_planned
                best, gain, rec.learned = _Best(k, cmd.copy(), track, ok), st.gain, True
            elif rec.status != "interrupted":
                gain *= 0.5  # not learned from: the next flight re-learns from the best, gentler
            rec.metrics = add_to_metrics(draw.refine_dir / f"flight_{k}", rec)
            _summary(draw, out, best)
            say(_flight_line(rec))
            if rec.contact is not None:
                say(f"  {rec.contact.line()}")
            if rec.status in ("interrupted", "link_lost"):
                out.stopped = f"stopped after flight {k}: {rec.reason or rec.status}"
                break
            if k < flights:
                base = best.command if best is not None else traj.command
                step = (correction(best.track, traj, ref, model, st, gain,
                                   learn_z=st.learn_z and not best.contact_ok)
                        if best is not None else 0.0)  # fmt: skip
                if best is not None and not np.any(np.abs(step) > 1e-7):
                    out.stopped = (
                        f"stopped after flight {k}: nothing left to learn (the x-y error of the "
                        f"best flight, {best.flight}, does not stand out of the positioning "
                        "noise, and its stylus contact was as planned)"
                    )
                    break
                why = bounds.describe(base + step)
                cmd, n_clipped = bounds.clip(base, base + step)
                if n_clipped:
                    say(f"  {n_clipped} setpoints held back at the bounds ({why})")
    except BaseException as e:  # Ctrl-C, or anything else: keep what was learned, then raise
        if isinstance(e, _Interrupted):
            out.records.append(e.record)
        out.stopped = (f"stopped: {CTRL_C}; the drone was landed" if isinstance(e, KeyboardInterrupt)
                       else f"stopped: {e}")  # fmt: skip
        _finish(draw, out, best, say)
        raise
    _finish(draw, out, best, say)
    return out


def _fly_one(k: int, flown: Trajectory, draw: DrawOutput, cfg: Config, backend: Backend,
             bounds: SetpointBounds, st: LearningSettings, model: ClosedLoopModel,
             say: Callable[[str], None]) -> tuple[FlightRecord, Tracking | None]:  # fmt: skip
    """Fly flight ``k`` into ``OUT/refine/flight_k`` and measure it; the tracking is None if the
    flight is not to be learned from (it did not land normally, or logged too little)."""
    from magnasketch.flight.run import fly

    assert flown.command is not None
    bounds.check(flown.command)  # never fly a setpoint outside, whatever the learning did
    folder = draw.refine_dir / f"flight_{k}"
    folder.mkdir(parents=True, exist_ok=True)
    write_trajectory(flown, folder / "setpoints.csv")
    ref = draw.reference
    tip_m = tip_body_m(cfg)
    guard = TrackingBound(flown.pos, ref.pos, _inking(draw), tip_m, st.bound_m, st.bound_s)
    say(f"flight {k}: {folder}")
    try:
        result = fly(flown, backend, cfg, folder, strokes=draw.strokes, guard=guard,
                     on_event=lambda m: say(f"  {m}"))  # fmt: skip
    except KeyboardInterrupt:
        rec = FlightRecord(k, "interrupted", CTRL_C, aborted=True)
        _measure_into(rec, folder, flown, draw, cfg, model)
        rec.metrics = add_to_metrics(folder, rec)
        raise _Interrupted(rec) from None
    status, reason = result.status, result.reason
    if status == "aborted" and reason == CTRL_C:
        status = "interrupted"
    rec = FlightRecord(k, status, reason, aborted=result.status != "landed")
    track = _measure_into(rec, folder, flown, draw, cfg, model)
    if status != "landed" or track is None or track.coverage < 0.9:
        return rec, None
    return rec, track


class _Interrupted(KeyboardInterrupt):
    """A KeyboardInterrupt carrying the record of the flight it stopped."""

    def __init__(self, record: FlightRecord) -> None:
        super().__init__(record.reason)
        self.record = record


def _measure_into(rec: FlightRecord, folder: Path, flown: Trajectory, draw: DrawOutput, cfg: Config,
                  model: ClosedLoopModel) -> Tracking | None:  # fmt: skip
    """Fill ``rec``'s errors from the flight's log; the tracking (None without a log)."""
    try:
        log = read_flight_log(folder / "log.csv")
    except Exception:  # noqa: BLE001 - no log (never connected): nothing to measure
        return None
    sampled = sample_flight(log, len(flown), flown.dt, cfg.flight.hold_s, tip_body_m(cfg))
    track = tracking(sampled, flown, draw.reference, model.tip_offset_m)
    rec.contact = check_contact(sampled.tip, sampled.body[:, 2], sampled.observed, track.inking,
                                flown.dt, touch_height_m(cfg))  # fmt: skip
    rec.tip_error_mean_m, rec.tip_error_p95_m, rec.observed = (
        track.mean_m,
        track.p95_m,
        track.coverage,
    )
    return track


def _inking(draw: DrawOutput) -> np.ndarray:
    from magnasketch.compensation import ink_weight

    return ink_weight(draw.reference)


def _flight_line(r: FlightRecord) -> str:
    err = f"{r.tip_error_mean_m * 1e3:.2f} mm mean, {r.tip_error_p95_m * 1e3:.2f} mm p95"
    what = "learned from" if r.learned else "not learned from"
    return f"flight {r.flight}: {r.status}{' (' + r.reason + ')' if r.reason else ''}; estimated tip error {err}; {what}"


def _summary(draw: DrawOutput, out: RefineResult, best: _Best | None) -> None:
    out.best_flight = best.flight if best is not None else None
    write_summary(draw.refine_dir / "summary.csv", out.records)


def _finish(draw: DrawOutput, out: RefineResult, best: _Best | None,
            say: Callable[[str], None]) -> None:  # fmt: skip
    """Write the best setpoints back and the summary; print the table."""
    draw.refine_dir.mkdir(parents=True, exist_ok=True)
    _summary(draw, out, best)
    if best is not None:
        out.best = with_command(draw.setpoints, best.command)
        out.written = write_back(draw, out.best)
    for line in table_lines(out.records, out.best_flight):
        say(line)
    if out.written:
        say(f"best setpoints (flight {out.best_flight}) written to {draw.out / 'setpoints.csv'}; "
            f"the previous ones kept as {draw.out / 'setpoints.before-refine.csv'}")  # fmt: skip
    else:
        say(f"{draw.out / 'setpoints.csv'} unchanged (no flight beat draw's setpoints)")
    if out.stopped:
        say(out.stopped)
