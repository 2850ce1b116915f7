"""The flight sequence's way down: the lift off the board, the abort lift, the landing (handed to
the high-level commander in the air), and the last resorts when something fails. A mixin of
:class:`magnasketch.flight.sequence.FlightSequence`, which owns the state it uses. Board frame."""

from __future__ import annotations

import math

import numpy as np

from magnasketch.firmware.supervisor import HL_ACTIVE
from magnasketch.flight.backend import LinkLost
from magnasketch.model.attitude import yaw_wxyz

HANDOVER_GAP_S = 0.05
"""Between the high-level landing and the notify-stop: the firmware queues the command to its
high-level task, and a notify-stop first would let the stopped planner output 'motors off'."""


class LandingSteps:
    """Lift, abort, land."""

    def _lift(self, mode: str) -> None:
        """Lift off the board, streamed (no mode change, so no PID reset in contact). If the
        magnet still holds the stylus after ``lift_timeout_s``, land in place instead of dragging
        the drone sideways."""
        flight_cfg = self.flight_cfg
        p0 = np.asarray(self._sp_pos, float).copy()
        if not np.all(np.isfinite(p0)):
            p0 = self._latest().pos.copy()
        self._sp_pos = p0
        self._sp_yaw = yaw_wxyz(self.traj.quat[-1])
        target = self._inside_volume(p0 + [0.0, 0.0, flight_cfg.lift_height_m])
        self._move(mode, target, self._sp_yaw, flight_cfg.lift_speed_mps, abortable=False)
        # the magnet and the stylus arm hold the drone on the board until the position integrators
        # build up: keep the target until it is clear, so the next move does not drag the stylus
        clear_z = p0[2] + 0.5 * (target[2] - p0[2])
        t_end = self.backend.clock() + flight_cfg.lift_timeout_s
        while self._latest().pos[2] < clear_z and self.backend.clock() < t_end:
            self._hold_here(mode, 0.1)
        self._streaming = False
        if self._latest().pos[2] < clear_z:
            self._land_in_place = True
            self._event(
                f"{mode}: still on the board after {flight_cfg.lift_timeout_s:g} s (the magnet holds the "
                "stylus): landing in place"
            )
            return
        self._event(f"{mode}: lifted off the board")

    def _abort_lift(self) -> None:
        self._event(f"aborting: {self._abort_reason}")
        if self._streaming:
            self._lift("abort")
            return
        p = np.asarray(self._sp_pos, float)
        if not np.all(np.isfinite(p)):
            p = self._latest().pos.copy()
        target = p + [0.0, 0.0, self.flight_cfg.lift_height_m]
        target[2] = max(target[2], self._start[2] + self.flight_cfg.lift_height_m)
        self._move("abort", self._inside_volume(target), self._sp_yaw, self.flight_cfg.goto_speed_mps,
                   abortable=False)  # fmt: skip

    def _inside_volume(self, p_board: np.ndarray) -> np.ndarray:
        """``p_board`` moved (in the world frame) into the flight volume."""
        w = self.backend.board.pos_to_world(p_board)
        w = np.clip(w, np.asarray(self.flight_cfg.volume_min_m), np.asarray(self.flight_cfg.volume_max_m))
        return self.backend.board.pos_to_board(w)

    def _land(self) -> None:
        """Streamed above the landing point (unless landing in place); there the high-level
        landing, the notify-stop 50 ms later, and the high-level stop once the estimate is on
        the ground."""
        flight_cfg = self.flight_cfg
        here = np.asarray(self._sp_pos, float)
        if not np.all(np.isfinite(here)):
            here = self._latest().pos.copy()
            self._sp_pos = here
        if self._land_in_place:
            xy = here[:2]
        else:
            xy = self._start[:2] if flight_cfg.land_at_takeoff else np.asarray(flight_cfg.landing_xy_m, float)
            z_to = float(self._start[2] + flight_cfg.takeoff_height_m)
            above = np.array([xy[0], xy[1], max(z_to, float(here[2]))])
            self._move("goto", above, self._sp_yaw, flight_cfg.goto_speed_mps, abortable=False)
        # the touch-down is the high-level commander's: once sent, a landing ends on the ground
        # with the motors stopped by the drone itself, whatever happens to the link
        tel = self._latest()
        dur = max(float(tel.pos[2] - self._start[2]) / flight_cfg.land_speed_mps, 0.5)
        self._mode = "land"
        self.backend.hl_land(float(self._start[2]), dur)
        self._handed_over = True
        self._wait(HANDOVER_GAP_S)  # the last streamed setpoint holds meanwhile (0.5 s watchdog)
        self.backend.notify_setpoint_stop(0)
        self._streaming = False
        self._sp_pos = np.array([xy[0], xy[1], self._start[2]])
        self._sp_vel = np.full(3, math.nan)
        self._event(f"land: {dur:.2f} s (high-level, keeping the heading)")
        self._confirm_landing(dur)
        self._wait(dur + flight_cfg.settle_s)
        self._mode = "landed"
        t_end = self.backend.clock() + 5.0
        while self._latest().pos[2] > self._start[2] + flight_cfg.landed_height_m:
            if self.backend.clock() > t_end:
                self._event("still above the landing height 5 s after the landing: not sending "
                            "the stop (the drone stops its motors when its landing ends)")  # fmt: skip
                self._airborne = False
                return
            self._tick()
        self.backend.hl_stop()
        self._airborne = False
        self._on_ground = True
        self._event("landed")
        self._wait(0.1)

    def _confirm_landing(self, dur: float) -> None:
        """Where the supervisor reports it, check that the high-level commander has taken over
        (within 0.3 s); if not, send the landing again (the priority is relaxed by now)."""
        t_end = self.backend.clock() + 0.3
        while self.backend.clock() < t_end:
            bits = self.backend.supervisor_info()
            if bits is None or bits & HL_ACTIVE:
                return
            self._tick()
        self._event("the high-level commander had not taken the landing over: sent again")
        self.backend.hl_land(float(self._start[2]), dur)

    def _wait(self, seconds: float) -> None:
        """Log ticks for ``seconds`` without sending anything (on the ground only)."""
        t_end = self.backend.clock() + seconds
        while self.backend.clock() < t_end:
            self._tick()

    def _emergency_land(self, reason: str) -> None:
        """After an exception in the air: lift off the board and land, as cleanly as possible."""
        if self._abort_reason is None:
            self._abort_reason = reason
        if self._handed_over:  # the drone's own landing is under way: streaming would stop it
            self._best_effort_land()
            return
        try:
            self._abort_lift()
            self._land()
        except LinkLost:
            self._best_effort_land()
        except BaseException:  # noqa: BLE001
            self._best_effort_land()
            raise

    def _best_effort_land(self) -> None:
        """The link is gone or broken: ask for a high-level landing in case anything still gets
        through (it takes over once the notify-stop arrives); otherwise the watchdog acts."""
        if not self._airborne:
            return
        try:
            self.backend.hl_land(float(self._start[2]), 3.0)
            self.backend.sleep_until(self.backend.clock() + HANDOVER_GAP_S)
            self.backend.notify_setpoint_stop(0)
        except Exception:  # noqa: BLE001 - nothing more can be done over a dead link
            pass

