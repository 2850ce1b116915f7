"""Setpoints, their priority and the watchdog (``commander.c``, ``crtp_commander_generic.c``).

- One setpoint slot with a timestamp and the priority of whoever wrote it: disabled 0, high-level
  commander 1, streamed low-level (CRTP) 2. A write is accepted if its priority is at least the
  current one; an accepted low-level setpoint stops the high-level planner.
- ``notify_setpoint_stop(remain_valid_ms)`` relaxes the priority so the high-level commander can
  take over and tells it the current state estimate; ``remain_valid_ms`` is ignored (firmware
  before 2022.01 backdated the last setpoint by it).
- Watchdog on the setpoint's age: over 500 ms -> level out (x/y disabled, roll = pitch = 0, yaw
  rate 0, z kept; the priority stays, so a stopped high-level planner does not take over); over
  2 s -> the null setpoint (motors off).
- The high-level commander writes its planner's setpoint every 10 ms while it has a plan; a
  stopped planner (also one stopped by a low-level setpoint) writes the null setpoint
  (``crtpCommanderHighLevelGetSetpoint``) once it has the priority.
- A watchdog shut-down of a drone that was being commanded to fly locks the commander (the
  firmware's supervisor): motors stay off and every later command is ignored until a reboot.
  With ``lock_on_watchdog=False`` the commander only reports the shut-down (``wdt_shutdown``) and
  leaves the decision to a supervisor (:mod:`magnasketch.firmware.supervisor`), which sets
  ``locked``.
"""

from __future__ import annotations

import numpy as np

from magnasketch.firmware.hl_planner import IDLE, Planner

PRIO_DISABLE, PRIO_HIGHLEVEL, PRIO_CRTP = 0, 1, 2
WDT_STABILIZE_S = 0.5
WDT_SHUTDOWN_S = 2.0

NULL, FULL_STATE, POSITION, HIGHLEVEL, LEVEL = "null", "full_state", "position", "hl", "level"
# controller-visible mode of each kind (x, y, z, attitude source); equal modes do not reset PIDs
_MODE = {
    NULL: ("off", "off", "off", "off"),
    FULL_STATE: ("abs", "abs", "abs", "quat"),
    POSITION: ("abs", "abs", "abs", "yaw"),
    HIGHLEVEL: ("abs", "abs", "abs", "yaw"),
    LEVEL: ("off", "off", "abs", "yawrate"),
}


class Setpoint:
    """A decoded setpoint in the board frame: m, m/s, m/s^2, rad, rad/s; quaternion xyzw."""

    __slots__ = ("kind", "pos", "vel", "acc", "yaw", "quat", "rates")

    def __init__(
        self,
        kind: str,
        pos: np.ndarray | None = None,
        vel: np.ndarray | None = None,
        acc: np.ndarray | None = None,
        yaw: float = 0.0,
        quat: np.ndarray | None = None,
        rates: np.ndarray | None = None,
    ) -> None:
        self.kind = kind
        self.pos = np.zeros(3) if pos is None else np.asarray(pos, float)
        self.vel = np.zeros(3) if vel is None else np.asarray(vel, float)
        self.acc = np.zeros(3) if acc is None else np.asarray(acc, float)
        self.yaw = float(yaw)
        self.quat = np.array([0.0, 0.0, 0.0, 1.0]) if quat is None else np.asarray(quat, float)
        self.rates = np.zeros(3) if rates is None else np.asarray(rates, float)

    @property
    def mode(self) -> tuple[str, str, str, str]:
        """The setpoint mode the controller compares to detect a mode change."""
        return _MODE[self.kind]

    @property
    def is_null(self) -> bool:
        """True for the motors-off setpoint."""
        return self.kind == NULL


class Commander:
    """The commander of one drone, stepped at 100 Hz by the vehicle."""

    def __init__(self, lock_on_watchdog: bool = True) -> None:
        self.lock_on_watchdog = lock_on_watchdog
        self.wdt_shutdown = False
        self.planner = Planner()
        self.slot = Setpoint(NULL)
        self.stamp = 0.0
        self.priority = PRIO_DISABLE
        self.last_state = (np.zeros(3), np.zeros(3), 0.0)
        self.locked = False

    def set_lowlevel(self, sp: Setpoint, t: float) -> bool:
        """A streamed setpoint arrives; it preempts (stops) the high-level commander."""
        if PRIO_CRTP < self.priority or self.locked:
            return False
        self.slot, self.stamp, self.priority = sp, t, PRIO_CRTP
        self.planner.stop()  # a stopped planner outputs 'motors off' once it has priority again
        return True

    def notify_setpoint_stop(self, remain_valid_ms: float, t: float) -> None:
        """Hand priority back to the high-level commander: the priority is relaxed, nothing else
        (``remain_valid_ms`` is ignored, as since firmware 2022.01)."""
        pos, vel, yaw = self.last_state
        self.planner.tell_state(pos, vel, yaw)
        self.priority = PRIO_DISABLE

    def tell_state(self, pos: np.ndarray, vel: np.ndarray, yaw: float) -> None:
        """The latest state estimate (used by the planner when it is not flying)."""
        self.last_state = (pos, vel, yaw)
        if self.planner.state == IDLE:
            self.planner.tell_state(pos, vel, yaw)

    def step(self, t: float) -> Setpoint:
        """The high-level commander's write, then the watchdog; returns the effective setpoint."""
        self.wdt_shutdown = False
        if self.locked:
            return Setpoint(NULL)
        if self.priority <= PRIO_HIGHLEVEL and not self.planner.disabled:
            ev = self.planner.evaluate(t)
            if ev is None:
                sp = Setpoint(NULL)
            else:
                sp = Setpoint(HIGHLEVEL, ev[0], ev[1], ev[2], ev[3])
            self.slot, self.stamp, self.priority = sp, t, PRIO_HIGHLEVEL
        age = t - self.stamp
        if age > WDT_SHUTDOWN_S:
            if not self.slot.is_null:
                self.wdt_shutdown = True
                if self.lock_on_watchdog:
                    self.locked = True
                    self.planner.stop()
            return Setpoint(NULL)
        if age > WDT_STABILIZE_S:  # the supervisor levels it out; the priority stays (2026.08)
            if self.slot.is_null:
                return self.slot
            return Setpoint(LEVEL, pos=self.slot.pos)
        return self.slot
