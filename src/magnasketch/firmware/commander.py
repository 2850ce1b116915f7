"""Setpoints, their priority and the watchdog (``commander.c``, ``crtp_commander_generic.c``).

- One setpoint slot with a timestamp and the priority of whoever wrote it: disabled 0, high-level
  commander 1, streamed low-level (CRTP) 2. A write is accepted if its priority is at least the
  current one; an accepted low-level setpoint stops the high-level planner.
- ``notify_setpoint_stop(remain_valid_ms)`` relaxes the priority (to the lowest, 1) so the
  high-level commander can
  take over and tells it the current state estimate; ``remain_valid_ms`` is ignored (firmware
  before 2022.01 backdated the last setpoint by it).
- A setpoint carries the firmware's per-axis modes (x, y, z, roll, pitch, yaw, quat: off,
  absolute, velocity) as ``crtp_commander_generic.c``'s decoders set them: full state and position
  (absolute x/y/z), velocity world (x/y/z velocity, yaw rate), hover (body-frame x/y velocity,
  absolute z, yaw rate), z-distance (roll/pitch angles, absolute z, yaw rate), alt-hold (roll/pitch
  angles, z velocity, yaw rate); builders below. The controllers read them in
  :mod:`magnasketch.firmware.controller_modes`.
- Watchdog on the setpoint's age: over 500 ms -> level out (x/y disabled, roll = pitch = 0, yaw
  rate 0, z mode and values kept; the priority stays, so a stopped high-level planner does not
  take over); over 2 s -> the null setpoint (motors off).
- The high-level commander writes its planner's setpoint every 10 ms while it has a plan; a
  stopped planner (also one stopped by a low-level setpoint) writes the null setpoint
  (``crtpCommanderHighLevelGetSetpoint``) once it has the priority; an invalid evaluation (NaN)
  disables the planner and the slot keeps its last setpoint (the watchdog then acts). ``hl`` is the
  high-level commander's memory, definitions and group mask
  (:mod:`magnasketch.firmware.hl_commander`).
- A watchdog shut-down of a drone that was being commanded to fly locks the commander (the
  firmware's supervisor): motors stay off and every later command is ignored until a reboot.
  With ``lock_on_watchdog=False`` the commander only reports the shut-down (``wdt_shutdown``) and
  leaves the decision to a supervisor (:mod:`magnasketch.firmware.supervisor`), which sets
  ``locked``.
"""

from __future__ import annotations

import numpy as np

from magnasketch.firmware.hl_commander import HighLevelCommander
from magnasketch.firmware.hl_planner import IDLE, Planner

PRIO_DISABLE, PRIO_HIGHLEVEL, PRIO_CRTP = 0, 1, 2
PRIO_LOWEST = PRIO_HIGHLEVEL
"""``COMMANDER_PRIORITY_LOWEST``: what a notify-stop relaxes the priority to (only a boot's
priority is "disabled", which re-locks the RPYT thrust)."""
WDT_STABILIZE_S = 0.5
WDT_SHUTDOWN_S = 2.0

NULL, FULL_STATE, POSITION, HIGHLEVEL, LEVEL = "null", "full_state", "position", "hl", "level"
VELOCITY_WORLD, HOVER, ZDISTANCE, ALTHOLD = "velocity_world", "hover", "zdistance", "althold"
RPYT, MANUAL, CPPM = "rpyt", "manual", "cppm"
OFF, ABS, VEL = "off", "abs", "vel"
"""Setpoint modes (``modeDisable``, ``modeAbs``, ``modeVelocity``)."""
# (x, y, z, roll, pitch, yaw, quat) of each kind, as the decoders set them; equal modes do not
# reset the PIDs (the firmware compares ``setpoint->mode``)
_MODE = {
    NULL: (OFF,) * 7,
    FULL_STATE: (ABS, ABS, ABS, OFF, OFF, OFF, ABS),
    POSITION: (ABS, ABS, ABS, OFF, OFF, ABS, OFF),
    HIGHLEVEL: (ABS, ABS, ABS, OFF, OFF, ABS, OFF),
    VELOCITY_WORLD: (VEL, VEL, VEL, OFF, OFF, VEL, OFF),
    HOVER: (VEL, VEL, ABS, OFF, OFF, VEL, OFF),
    ZDISTANCE: (OFF, OFF, ABS, ABS, ABS, VEL, OFF),
    ALTHOLD: (OFF, OFF, VEL, ABS, ABS, VEL, OFF),
    LEVEL: (OFF, OFF, ABS, ABS, ABS, VEL, OFF),
    RPYT: (OFF, OFF, OFF, ABS, ABS, VEL, OFF),  # the default flight modes; see firmware.rpyt
    MANUAL: (OFF, OFF, OFF, ABS, ABS, VEL, OFF),
    CPPM: (OFF, OFF, OFF, ABS, ABS, VEL, OFF),
}


class Setpoint:
    """A decoded setpoint (``setpoint_t``) in the board frame: m, m/s, m/s^2, rad, rad/s;
    quaternion xyzw. ``rates`` are the attitude rates (roll, pitch, yaw; the yaw rate of the
    yaw-velocity modes); ``attitude_deg`` the roll and (legacy, nose up positive) pitch angles of
    the attitude modes; ``velocity_body``: x/y velocities in the yaw-aligned body frame (hover).
    ``modes`` defaults to the kind's (x, y, z, roll, pitch, yaw, quat) modes. ``thrust`` (PWM
    counts of 65535) is what the controllers use when z is off (RPYT, manual, CPPM); ``rates``
    hold the firmware's ``attitudeRate`` fields (rad/s here): the PID's rate loop takes the roll
    and legacy pitch rate of an axis in velocity mode."""

    __slots__ = ("kind", "pos", "vel", "acc", "yaw", "quat", "rates", "attitude_deg",
                 "velocity_body", "modes", "thrust")  # fmt: skip

    def __init__(
        self,
        kind: str,
        pos: np.ndarray | None = None,
        vel: np.ndarray | None = None,
        acc: np.ndarray | None = None,
        yaw: float = 0.0,
        quat: np.ndarray | None = None,
        rates: np.ndarray | None = None,
        *,
        attitude_deg: tuple[float, float] = (0.0, 0.0),
        velocity_body: bool = False,
        modes: tuple[str, ...] | None = None,
        thrust: float = 0.0,
    ) -> None:
        self.kind = kind
        self.pos = np.zeros(3) if pos is None else np.asarray(pos, float)
        self.vel = np.zeros(3) if vel is None else np.asarray(vel, float)
        self.acc = np.zeros(3) if acc is None else np.asarray(acc, float)
        self.yaw = float(yaw)
        self.quat = np.array([0.0, 0.0, 0.0, 1.0]) if quat is None else np.asarray(quat, float)
        self.rates = np.zeros(3) if rates is None else np.asarray(rates, float)
        self.attitude_deg = (float(attitude_deg[0]), float(attitude_deg[1]))
        self.velocity_body = bool(velocity_body)
        self.modes = tuple(modes) if modes is not None else _MODE[kind]
        self.thrust = float(thrust)

    @property
    def mode(self) -> tuple[str, ...]:
        """The setpoint modes (x, y, z, roll, pitch, yaw, quat) the controller compares to
        detect a mode change."""
        return self.modes

    @property
    def is_null(self) -> bool:
        """True for the motors-off setpoint."""
        return self.kind == NULL

    def leveled(self) -> Setpoint:
        """What the supervisor makes of it in "warning, level out" (``supervisorOverrideSetpoint``):
        x/y off, roll = pitch = 0 (absolute), yaw rate 0; z (mode and values) kept."""
        x, y, z, *_rest, quat = self.modes
        rates = np.array([self.rates[0], self.rates[1], 0.0])
        return Setpoint(LEVEL, self.pos, self.vel, self.acc, self.yaw, self.quat, rates,
                        velocity_body=self.velocity_body,
                        modes=(OFF, OFF, z, ABS, ABS, VEL, quat), thrust=self.thrust)  # fmt: skip


def velocity_world(vel: np.ndarray, yawrate_radps: float) -> Setpoint:
    """``velocityDecoder``: world (board) frame velocity (m/s) and yaw rate (rad/s)."""
    return Setpoint(VELOCITY_WORLD, vel=vel, rates=np.array([0.0, 0.0, yawrate_radps]))


def hover(vx_body: float, vy_body: float, yawrate_radps: float, z_m: float) -> Setpoint:
    """``hoverDecoder``: body-frame x/y velocity (m/s), yaw rate (rad/s), absolute z (m)."""
    return Setpoint(HOVER, pos=np.array([0.0, 0.0, z_m]), vel=np.array([vx_body, vy_body, 0.0]),
                    rates=np.array([0.0, 0.0, yawrate_radps]), velocity_body=True)  # fmt: skip


def zdistance(roll_deg: float, pitch_deg: float, yawrate_radps: float, z_m: float) -> Setpoint:
    """``zDistanceDecoder``: roll / legacy pitch angles (deg), yaw rate (rad/s), absolute z (m)."""
    return Setpoint(ZDISTANCE, pos=np.array([0.0, 0.0, z_m]),
                    rates=np.array([0.0, 0.0, yawrate_radps]),
                    attitude_deg=(roll_deg, pitch_deg))  # fmt: skip


def althold(roll_deg: float, pitch_deg: float, yawrate_radps: float, vz_mps: float) -> Setpoint:
    """``altHoldDecoder``: roll / legacy pitch angles (deg), yaw rate (rad/s), z velocity (m/s)."""
    return Setpoint(ALTHOLD, vel=np.array([0.0, 0.0, vz_mps]),
                    rates=np.array([0.0, 0.0, yawrate_radps]),
                    attitude_deg=(roll_deg, pitch_deg))  # fmt: skip


class Commander:
    """The commander of one drone, stepped at 100 Hz by the vehicle."""

    def __init__(self, lock_on_watchdog: bool = True) -> None:
        self.lock_on_watchdog = lock_on_watchdog
        self.wdt_shutdown = False
        self.planner = Planner()
        self.hl = HighLevelCommander(self.planner)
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
        """Hand priority back to the high-level commander: the priority is relaxed to the lowest
        (``COMMANDER_PRIORITY_LOWEST``, the high-level commander's), nothing else
        (``remain_valid_ms`` is ignored, as since firmware 2022.01)."""
        pos, vel, yaw = self.last_state
        self.planner.tell_state(pos, vel, yaw)
        self.priority = PRIO_LOWEST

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
            ev = self.planner.evaluate_ev(t)
            if ev is not None and not ev.valid:
                self.planner.disable()  # the firmware keeps the last setpoint
            else:
                sp = Setpoint(NULL) if ev is None else Setpoint(HIGHLEVEL, ev.pos, ev.vel, ev.acc,
                                                                ev.yaw)  # fmt: skip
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
            return self.slot.leveled()
        return self.slot
