"""The flight sequence's ``paper`` profiles: the paper's way of flying (``config.paper``).

``paper`` (its low-level flights): idle 0.2 s, high-level take-off to ``takeoff_height_m``, settle,
high-level go_to ``approach_height_m`` above the first point, the first full-state setpoint held
``hold_s`` (``hold_height_m`` above it), every sample streamed once per step (+ the host's
``setpoint_overhead_s``), then notify-stop and a high-level landing. ``paper-hl`` (its high-level
baseline): the same take-off, then one high-level go_to per waypoint at ``waypoint_speed_mps`` with
cflib ``PositionHlCommander``'s duration rule (distance from its remembered position / speed,
then sleep that long), then the landing.

One log row per 10 ms (one per waypoint in the baseline), the ``sp_*`` columns holding the setpoint
sent, logged after the step it commanded, as the paper's scripts logged; no fault monitor (the
scripts had none), but an abort (Ctrl-C) lands it at once. A mixin of :class:`magnasketch.flight.sequence.FlightSequence`. The high-level
commands go to the virtual drone as cflib's defaults send them (yaw 0, setpoints truncated to mm);
its high-level moves keep hovering if the link is lost, so these profiles fly on the built-in
simulator only. Board frame.
"""

from __future__ import annotations

import numpy as np

from magnasketch.crtp.codec import quantize_full_state
from magnasketch.errors import UserError
from magnasketch.flight.simbackend import SimBackend

PROFILES = ("ours", "paper", "paper-hl")
"""``ours``: the streamed sequence of :mod:`magnasketch.flight.sequence`; the paper's two."""
LOG_PERIOD_S = 0.01
IDLE_S = 0.2


class _Crashed(Exception):
    """Internal: the virtual drone crashed; the flight ends where it is."""


class _Landing(Exception):
    """Internal: an abort was asked for (Ctrl-C, a log that cannot be written): land now."""


def volume_check(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, what: str) -> None:
    """Refuse ``pos`` (N, 3, m) with a row outside the box ``lo``..``hi`` (the same frame: the
    built-in simulator's board frame is its world frame)."""
    bad = np.any((pos < lo) | (pos > hi), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise UserError(
            f"{what}: row {i + 1} position {np.round(pos[i], 3).tolist()} m is outside the flight "
            f"volume {list(lo)}..{list(hi)}; move it or widen flight.volume_min_m/volume_max_m"
        )


def paper_duration(profile: str, cfg, pos: np.ndarray) -> float:  # noqa: ANN001
    """Expected flight time (s) of a paper profile over ``pos`` (for progress bars)."""
    pc = cfg.paper
    base = IDLE_S + pc.takeoff_duration_s + pc.settle_s + pc.land_duration_s
    if profile == "paper":
        hover = np.array([pos[0, 0], pos[0, 1], pc.takeoff_height_m])
        approach = pos[0] + [0.0, 0.0, pc.approach_height_m]
        goto_s = max(float(np.linalg.norm(approach - hover)) / pc.goto_speed_mps, 0.5)
        step = LOG_PERIOD_S + pc.setpoint_overhead_s
        return base + pc.settle_s + goto_s + pc.hold_s + len(pos) * step + 0.8
    length = float(np.linalg.norm(np.diff(pos, axis=0), axis=1).sum())
    total = base + length / pc.waypoint_speed_mps + len(pos) * pc.waypoint_overhead_s + 3.0
    return total + (pc.takeoff_height_m / pc.goto_speed_mps if pc.hold_height_m > 0 else 0.0)


class PaperSteps:
    """The paper's take-off, approach, streaming or waypoints, and landing."""

    def _check_paper(self) -> None:
        """Refuse what the paper's sequence cannot fly, before connecting: another backend than
        the built-in simulator, points outside the volume (the drawing, the take-off height above
        the start, the held first point), a trajectory not at 100 Hz."""
        if not isinstance(self.backend, SimBackend) or self.backend.name != "sim":
            raise UserError(
                "the paper's flight profile flies high-level moves that hover on when the link is "
                "lost: it runs on the built-in simulator only"
            )
        flight_cfg, pc, pos = self.cfg.flight, self.cfg.paper, self.traj.pos
        what = "trajectory" if self.profile == "paper" else "reference"
        lo, hi = np.array(flight_cfg.volume_min_m), np.array(flight_cfg.volume_max_m)
        volume_check(pos, lo, hi, what)
        extra = np.array([[pos[0, 0], pos[0, 1], pc.takeoff_height_m],
                          pos[0] + [0.0, 0.0, max(pc.hold_height_m, pc.approach_height_m)]])  # fmt: skip
        volume_check(extra, lo, hi, "the take-off or the approach")
        if self.profile == "paper" and abs(self.traj.dt - LOG_PERIOD_S) > 1e-6:
            raise UserError(
                f"trajectory step is {self.traj.dt:g} s; the sequence streams at 100 Hz: "
                "resample to 0.01 s"
            )

    def _fly_paper(self) -> None:
        b, pc = self.backend, self.cfg.paper
        assert isinstance(b, SimBackend)  # _check_paper refused any other
        self._vehicle = b.vehicle
        self._start = np.asarray(b.telemetry().pos, float).copy()  # where an emergency lands
        self._t0 = self._next = b.clock()
        self._sp_pos = self._sp_vel = np.full(3, np.nan)
        try:
            self._paper_row("idle", advance=False)
            self._paper_wait(IDLE_S, "idle")
            self._airborne = self.result.took_off = True
            self._vehicle.hl_takeoff(pc.takeoff_height_m, pc.takeoff_duration_s)
            self._paper_wait(pc.takeoff_duration_s + pc.settle_s, "takeoff")
            if not self._paper_rose():
                return
            if self.profile == "paper":
                self._paper_approach()
                self._paper_stream()
            else:
                self._paper_waypoints()
            self._paper_land()
        except _Landing:
            self._event(f"aborting: {self._abort_reason}")
            try:
                self._paper_land()
            except _Crashed:
                self._airborne = False
        except _Crashed:
            self._airborne = False
            self.request_abort(self._vehicle.status)

    def _paper_land(self) -> None:
        """The scripts' landing: notify-stop, then a high-level landing of fixed duration."""
        pc = self.cfg.paper
        self._vehicle.notify_setpoint_stop(100)
        self._vehicle.hl_land(0.0, pc.land_duration_s)
        self._handed_over = True  # the high-level landing has the drone
        self._sp_pos = self._sp_vel = np.full(3, np.nan)
        self._paper_wait(pc.land_duration_s + 0.3, "land")
        self._paper_wait(0.5, "landed")
        self._airborne = False

    def _paper_rose(self) -> bool:
        """Off the floor by a centimetre after the take-off (a short one is still climbing)."""
        v, pc = self._vehicle, self.cfg.paper
        z = float(v.true_state()[2])
        if z >= v.floor_z + min(0.01, 0.5 * (pc.takeoff_height_m - v.floor_z)):
            return True
        v.abort(
            f"failed: did not take off (z = {z:.3f} m after {pc.takeoff_duration_s:g} s; "
            "is the thrust below the weight plus the contact pull?)"
        )
        self._airborne = self.result.took_off = False
        self.request_abort(v.status)
        return False

    def _paper_approach(self) -> None:
        pc, x0 = self.cfg.paper, self.traj.pos[0]
        approach = x0 + np.array([0.0, 0.0, pc.approach_height_m])
        hover = np.array([x0[0], x0[1], pc.takeoff_height_m])
        goto_s = max(float(np.linalg.norm(approach - hover)) / pc.goto_speed_mps, 0.5)
        self._vehicle.hl_go_to(*approach, 0.0, goto_s)
        self._paper_wait(goto_s + pc.settle_s, "goto")

    def _paper_stream(self) -> None:
        """Hold the first sample (``hold_height_m`` up), then stream each sample once."""
        traj, pc = self.traj, self.cfg.paper
        period = LOG_PERIOD_S + pc.setpoint_overhead_s
        hold = int(round(pc.hold_s / period))
        lift = np.array([0.0, 0.0, pc.hold_height_m])
        t_start = self.backend.clock()
        for k in range(-hold, len(traj)):
            i = max(k, 0)
            q = traj.quat[i]
            sp = quantize_full_state(
                traj.command_pos[i] + (lift if k < 0 else 0.0), traj.vel[i], traj.acc[i],
                np.array([q[1], q[2], q[3], q[0]]), traj.rates[i],
            )  # fmt: skip
            self._vehicle.setpoint_full_state(*sp)
            self._sp_pos, self._sp_vel = sp[0], sp[1]
            self._ref_pos = traj.pos[i] if traj.command is not None else np.full(3, np.nan)
            self._next = t_start + (k + hold + 1) * period
            self._paper_row("hold" if k < 0 else "draw")
        self._ref_pos = np.full(3, np.nan)

    def _paper_waypoints(self) -> None:
        """One go_to per waypoint, each lasting its distance / speed (cflib's rule)."""
        b, pc, pts = self.backend, self.cfg.paper, self.traj.pos
        here = np.array([pts[0, 0], pts[0, 1], pc.takeoff_height_m])
        if pc.hold_height_m > 0:  # the paper's script: go_to the start, that high
            above = pts[0] + np.array([0.0, 0.0, pc.hold_height_m])
            dur = float(np.linalg.norm(above - here)) / pc.goto_speed_mps
            self._vehicle.hl_go_to(*above, 0.0, dur)
            here = above
            self._paper_wait(dur, "goto")
        debt = 0.0
        for p in pts:
            dur = float(np.linalg.norm(p - here)) / pc.waypoint_speed_mps
            self._vehicle.hl_go_to(*p, 0.0, dur)
            here = p
            # the host sleeps `dur` (+ overhead); the log advances whole 10 ms frames
            debt += dur + pc.waypoint_overhead_s
            n = int(debt / LOG_PERIOD_S)
            debt -= n * LOG_PERIOD_S
            self._next = b.clock() + n * LOG_PERIOD_S
            self._sp_pos, self._sp_vel = p, np.zeros(3)
            self._paper_row("draw")

    def _paper_wait(self, seconds: float, mode: str) -> None:
        """Advance ``seconds``, a log row every 10 ms."""
        for _ in range(int(round(seconds / LOG_PERIOD_S))):
            self._next = self.backend.clock() + LOG_PERIOD_S
            self._paper_row(mode)

    def _paper_row(self, mode: str, advance: bool = True) -> None:
        """Advance to ``_next`` (unless ``advance`` is False), log a row, stop on a crash."""
        if advance:
            self.backend.sleep_until(self._next)
        self._mode = mode
        self._tick(wait=False, sent=(self._sp_pos, self._sp_vel))
        if self._vehicle.crashed:
            raise _Crashed
        if self._abort_reason is not None and self._airborne and not self._handed_over:
            raise _Landing
