"""The high-level commander's planner (``planner.c`` / ``pptraj.c``): take-off, go_to, land, stop.

Each command plans one 7th-order polynomial per axis (x, y, z, yaw) over the given duration,
from the start state (position, velocity, acceleration, zero jerk) to the goal at rest (zero
velocity, acceleration and jerk). The start is the planner's own current setpoint while it is
flying, else the last known state estimate (what the firmware is told when the low-level commander
hands back priority). ``start_trajectory`` runs an uploaded piecewise polynomial instead (each
piece a duration and (4, 8) coefficients). Take-off (from the estimate, at rest) and landing go
straight up or down and turn to the commanded yaw by the shortest way, or keep the current yaw
(``useCurrentYaw``: ``yaw_rad=None``). (The firmware's ``plan_takeoff_or_landing`` also starts a
landing at rest; here a landing keeps the start's velocity and acceleration, like go_to.)
Take-off is refused while flying, landing while landing; after a landing finishes the planner
stops, and a stopped planner asks for motors off. A low-level setpoint *disables* the planner
(stopped, and the commander stops listening to it until its next command). World frame, m, s, rad.
"""

from __future__ import annotations

import math

import numpy as np

IDLE, FLYING, LANDING = "idle", "flying", "landing"


def _poly7(p0: float, v0: float, a0: float, p1: float, T: float) -> np.ndarray:
    """Coefficients c0..c7 (ascending) of a 7th-order polynomial on [0, T] with the given start
    position/velocity/acceleration and zero start jerk, ending at ``p1`` at rest (zero v, a, j)."""
    A = np.zeros((8, 8))
    b = np.zeros(8)
    # start: p, v, a, j
    A[0, 0], A[1, 1], A[2, 2], A[3, 3] = 1.0, 1.0, 2.0, 6.0
    b[0], b[1], b[2] = p0, v0, a0
    for k in range(8):
        A[4, k] = T**k
        if k >= 1:
            A[5, k] = k * T ** (k - 1)
        if k >= 2:
            A[6, k] = k * (k - 1) * T ** (k - 2)
        if k >= 3:
            A[7, k] = k * (k - 1) * (k - 2) * T ** (k - 3)
    b[4] = p1
    return np.linalg.solve(A, b)


def _eval(c: np.ndarray, t: float) -> tuple[float, float, float]:
    p = v = a = 0.0
    for k in range(8):
        p += c[k] * t**k
        if k >= 1:
            v += k * c[k] * t ** (k - 1)
        if k >= 2:
            a += k * (k - 1) * c[k] * t ** (k - 2)
    return p, v, a


class Planner:
    """Plans and evaluates high-level trajectories. ``t`` is the simulation time (s)."""

    def __init__(self) -> None:
        self.state = IDLE
        self._coef: np.ndarray | None = None  # (4, 8): x, y, z, yaw
        self._pieces: list[tuple[float, np.ndarray]] = []  # an uploaded trajectory, if running
        self._t0 = 0.0
        self._T = 0.0
        self._known = (np.zeros(3), np.zeros(3), 0.0)  # last known pos, vel, yaw
        self._t_end: float | None = None  # end of the last plan (kept after a stop)
        self.disabled = False

    def tell_state(self, pos: np.ndarray, vel: np.ndarray, yaw_rad: float) -> None:
        """Remember the state estimate (the start of the next plan when not flying)."""
        self._known = (np.asarray(pos, float).copy(), np.asarray(vel, float).copy(), yaw_rad)

    def stop(self) -> None:
        """Stop (also a disabled planner): it then outputs 'motors off' until its next command."""
        self.state = IDLE
        self._coef = None
        self._pieces = []
        self.disabled = False

    def disable(self) -> None:
        """Stopped by a low-level setpoint: not producing setpoints until its next command."""
        self.stop()
        self.disabled = True

    def _start(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        if self.state != IDLE and self._coef is not None:
            ev = self.evaluate(t)
            assert ev is not None
            return ev[0], ev[1], ev[2], ev[3]
        pos, vel, yaw = self._known
        return pos.copy(), vel.copy(), np.zeros(3), yaw

    def _plan(
        self,
        t: float,
        start: tuple[np.ndarray, np.ndarray, np.ndarray, float],
        goal: np.ndarray,
        goal_yaw: float,
        duration: float,
    ) -> None:
        p0, v0, a0, y0 = start
        T = max(float(duration), 1e-3)
        dyaw = math.remainder(goal_yaw - y0, 2 * math.pi)
        self._coef = np.array(
            [_poly7(p0[i], v0[i], a0[i], goal[i], T) for i in range(3)]
            + [_poly7(y0, 0.0, 0.0, y0 + dyaw, T)]
        )
        self._pieces = []
        self._t0, self._T = t, T
        self._t_end = t + T
        self.disabled = False

    def start_trajectory(self, pieces: list[tuple[float, np.ndarray]], t: float) -> bool:
        """Run an uploaded trajectory from its own start (absolute); then hold its end."""
        if not pieces:
            return False
        self._pieces = [(float(d), np.asarray(c, float)) for d, c in pieces]
        self._coef = self._pieces[0][1]
        self._t0, self._T = t, sum(d for d, _ in self._pieces)
        self._t_end = t + self._T
        self.disabled = False
        self.state = FLYING
        return True

    def takeoff(
        self, height_m: float, duration_s: float, t: float, yaw_rad: float | None = 0.0
    ) -> bool:
        """Rise from the estimate to ``height_m`` (absolute z), turning to ``yaw_rad`` (None: keep
        the current yaw). Refused (False) while flying."""
        if self.state != IDLE:
            return False
        pos, _, yaw = self._known
        goal_yaw = yaw if yaw_rad is None else float(yaw_rad)
        start = (pos.copy(), np.zeros(3), np.zeros(3), yaw)
        self._plan(t, start, np.array([pos[0], pos[1], height_m]), goal_yaw, duration_s)
        self.state = FLYING
        return True

    def land(
        self, height_m: float, duration_s: float, t: float, yaw_rad: float | None = 0.0
    ) -> bool:
        """Descend to ``height_m`` (absolute z) in ``duration_s``, turning to ``yaw_rad`` (None:
        keep the current yaw), then stop (motors off). Refused (False) while landing."""
        if self.state == LANDING:
            return False
        start = self._start(t)
        goal_yaw = start[3] if yaw_rad is None else float(yaw_rad)
        self._plan(t, start, np.array([start[0][0], start[0][1], height_m]), goal_yaw, duration_s)
        self.state = LANDING
        return True

    def go_to(self, goal_m: np.ndarray, yaw_rad: float, duration_s: float, t: float,
              relative: bool = False) -> bool:  # fmt: skip
        """Move to ``goal_m`` (x, y, z) and ``yaw_rad``, absolute or relative to the start, in
        ``duration_s``."""
        start = self._start(t)
        goal = np.array(goal_m, float)
        gyaw = yaw_rad
        if relative:
            goal = goal + start[0]
            gyaw = yaw_rad + start[3]
        self._plan(t, start, goal, gyaw, duration_s)
        self.state = FLYING
        return True

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
        """(pos, vel, acc, yaw) at ``t``; None when stopped (motors off). Landing ends in a stop."""
        if self.state == IDLE or self._coef is None:
            return None
        tau = t - self._t0
        if tau >= self._T:
            if self.state == LANDING:
                self.stop()
                return None
            tau = self._T
        tau = max(tau, 0.0)
        coef = self._coef
        for d, c in self._pieces:  # an uploaded trajectory: the piece that covers tau
            coef = c
            if tau <= d:
                break
            tau -= d
        else:
            tau = min(tau, self._pieces[-1][0]) if self._pieces else tau
        ev = [_eval(coef[i], tau) for i in range(4)]
        pos = np.array([ev[0][0], ev[1][0], ev[2][0]])
        vel = np.array([ev[0][1], ev[1][1], ev[2][1]])
        acc = np.array([ev[0][2], ev[1][2], ev[2][2]])
        return pos, vel, acc, ev[3][0]

    def finished(self, t: float) -> bool:
        """True when the current plan's duration has passed (or nothing is planned)."""
        return self._coef is None or t - self._t0 >= self._T

    def trajectory_finished(self, t: float) -> bool:
        """The firmware's "trajectory finished": the last plan's end has passed (still true after
        a stop; false before the first plan)."""
        return self._t_end is not None and t >= self._t_end
