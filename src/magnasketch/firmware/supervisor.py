"""The supervisor (``supervisor.c``, ``supervisor_state_machine.c``): arming, flying, locking.

States and transitions as in the firmware (one transition per update, here every 10 ms):

- an emergency stop, in any state: free fall -> locked;
- pre-flight checks not passed -> passed, unless tumbled;
- passed -> ready to fly once armed (the firmware arms itself on entering "passed" unless it is
  built with ``CONFIG_MOTORS_REQUIRE_ARMING``); back to "not passed" if tumbled;
- ready to fly -> flying when a motor runs; back to "passed" after 30 s armed on the ground
  (``PREFLIGHT_TIMEOUT_MS``), to "not passed" if disarmed or tumbled;
- flying -> free fall -> locked on a commander-watchdog shut-down or a disarm; tumbled in flight:
  crashed and locked; -> warning, level out after 0.5 s without a setpoint; -> landed when no
  motor has run for 2 s; landed -> reset after 3 s (``LANDING_TIMEOUT_MS``) -> not passed;
- locked stays locked until a reboot (so does a crash: crashed and locked).

Entering any state but ready / flying / level-out / landed disarms. Motors may run only in ready,
flying, level-out and landed (``can fly``); elsewhere every setpoint is replaced by the null
setpoint and the high-level commander refuses commands. An emergency stop request is latched; the
emergency-stop watchdog, once refreshed, trips 1 s after its last refresh. Tumbled: the body z axis
(accelerometer z, g) below 0.5 for 1 s or below -0.2 for 0.1 s, free fall excepted.
"""

from __future__ import annotations

PREFLIGHT, PREFLIGHT_PASSED, READY, FLYING, LANDED, RESET, LEVEL_OUT, FREE_FALL, LOCKED = (
    "preflight", "preflight_passed", "ready", "flying", "landed", "reset", "level_out",
    "free_fall", "locked",
)  # fmt: skip
MOTORS_ALLOWED = (READY, FLYING, LEVEL_OUT, LANDED)

IS_FLYING_HYSTERESIS_S = 2.0
PREFLIGHT_TIMEOUT_S = 30.0
LANDING_TIMEOUT_S = 3.0
ESTOP_WATCHDOG_S = 1.0
WDT_WARNING_S = 0.5
TILT_ACC_Z, TILT_TIME_S = 0.5, 1.0
UPSIDE_DOWN_ACC_Z, UPSIDE_DOWN_TIME_S = -0.2, 0.1

# supervisor.info bits
(CAN_BE_ARMED, IS_ARMED, AUTO_ARM, CAN_FLY, IS_FLYING, IS_TUMBLED, IS_LOCKED, IS_CRASHED,
 HL_ACTIVE, HL_FINISHED, HL_DISABLED, DECK_FAULT) = (1 << i for i in range(12))  # fmt: skip


class Supervisor:
    """The supervisor of one drone. ``t`` is the simulation time (s)."""

    def __init__(self, require_arming: bool = False) -> None:
        self.auto_arm = not require_arming
        self.state = PREFLIGHT
        self.armed = False
        self.crashed = False
        self.tumbled = False
        self.estop = False  # a latched emergency-stop request (CRTP or stabilizer.stop)
        self.estop_watchdog_t: float | None = None  # last refresh of the e-stop watchdog
        self.lock_reason = ""
        self._thrust_t: float | None = None
        self._tumble_t0: float | None = None
        self._armed_t = 0.0
        self._landed_t = 0.0

    # ----- requests -----
    @property
    def can_arm(self) -> bool:
        """True in "pre-flight checks passed" (an arming request is accepted)."""
        return self.state == PREFLIGHT_PASSED

    @property
    def can_fly(self) -> bool:
        """True when the motors are allowed to run."""
        return self.state in MOTORS_ALLOWED

    @property
    def is_flying(self) -> bool:
        """The firmware's "is flying": flying or levelling out."""
        return self.state in (FLYING, LEVEL_OUT)

    @property
    def locked(self) -> bool:
        """Locked until a reboot."""
        return self.state == LOCKED

    def request_arming(self, do_arm: bool) -> bool:
        """``supervisorRequestArming``: True if the request was accepted (or already so)."""
        if do_arm == self.armed:
            return True
        if do_arm and not self.can_arm:
            return False
        self.armed = do_arm
        return True

    def emergency_stop(self) -> None:
        """An emergency stop request (latched until a reboot)."""
        self.estop = True

    def refresh_estop_watchdog(self, t: float) -> None:
        """The emergency-stop watchdog is refreshed (and active from now on)."""
        self.estop_watchdog_t = t

    def lock(self, reason: str) -> None:
        """Lock now (a crash, or the simulator ending the flight): motors off until a reboot."""
        if self.state != LOCKED:
            self.lock_reason = reason
            self._enter(LOCKED, 0.0)

    def crash(self) -> None:
        """A crash: crashed and locked."""
        self.crashed = True
        self.lock("crash")

    # ----- the periodic update -----
    def update(
        self,
        t: float,
        motors_running: bool,
        acc_z: float,
        free_fall: bool,
        setpoint_age_s: float,
        wdt_shutdown: bool,
    ) -> None:
        """One supervisor step: conditions, then at most one transition.

        ``acc_z`` is the body z of the specific force in g, ``setpoint_age_s`` the age of the
        commander's setpoint, ``wdt_shutdown`` the commander watchdog's shut-down.
        """
        if motors_running:
            self._thrust_t = t
        flying = self._thrust_t is not None and t - self._thrust_t < IS_FLYING_HYSTERESIS_S
        self.tumbled = self._tumble_check(t, acc_z, free_fall)
        stop = self.estop or (
            self.estop_watchdog_t is not None and t >= self.estop_watchdog_t + ESTOP_WATCHDOG_S
        )
        s, new = self.state, self.state
        if stop and s not in (FREE_FALL, LOCKED):
            new = FREE_FALL
            self.lock_reason = "emergency stop"
        elif s == PREFLIGHT:
            new = PREFLIGHT if self.tumbled else PREFLIGHT_PASSED
        elif s == PREFLIGHT_PASSED:
            if self.tumbled:
                new = PREFLIGHT
            elif self.armed:
                new = READY
        elif s == READY:
            if self.tumbled or not self.armed:
                new = PREFLIGHT
            elif flying:
                new = FLYING
            elif t - self._armed_t > PREFLIGHT_TIMEOUT_S:
                new = PREFLIGHT_PASSED
        elif s in (FLYING, LEVEL_OUT):
            if self.tumbled:
                self.crashed = True
                new = FREE_FALL
                self.lock_reason = "tumbled"
            elif wdt_shutdown or not self.armed:
                new = FREE_FALL
                self.lock_reason = "watchdog" if wdt_shutdown else "disarmed in flight"
            elif s == FLYING and setpoint_age_s > WDT_WARNING_S:
                new = LEVEL_OUT
            elif s == LEVEL_OUT and setpoint_age_s <= WDT_WARNING_S:
                new = FLYING
            elif s == FLYING and not flying:
                new = LANDED
        elif s == LANDED:
            if t - self._landed_t > LANDING_TIMEOUT_S:
                new = RESET
            elif flying:
                new = FLYING
        elif s == RESET:
            new = PREFLIGHT
        elif s == FREE_FALL:
            new = LOCKED
        if new != s:
            self._enter(new, t)

    def boot(self, t: float) -> None:
        """Settle the state after power-on (the steps a real drone takes before a client connects)."""
        for _ in range(4):
            self.update(t, False, 1.0, False, 0.0, False)

    def _enter(self, state: str, t: float) -> None:
        self.state = state
        if state == READY:
            self._armed_t = t
        if state == LANDED:
            self._landed_t = t
        if state not in MOTORS_ALLOWED:
            self.request_arming(False)
        if self.auto_arm and state == PREFLIGHT_PASSED:
            self.request_arming(True)

    def _tumble_check(self, t: float, acc_z: float, free_fall: bool) -> bool:
        if free_fall:
            self._tumble_t0 = None
        if acc_z < TILT_ACC_Z:
            if self._tumble_t0 is None:
                self._tumble_t0 = t
            dt = t - self._tumble_t0
            return (acc_z < UPSIDE_DOWN_ACC_Z and dt > UPSIDE_DOWN_TIME_S) or dt > TILT_TIME_S
        self._tumble_t0 = None
        return False

    def info(self) -> int:
        """The supervisor part of ``supervisor.info`` (bits 0-7; the high-level bits are added by
        whoever knows the planner)."""
        states = (
            (self.can_arm, CAN_BE_ARMED), (self.armed, IS_ARMED), (self.auto_arm, AUTO_ARM),
            (self.can_fly, CAN_FLY), (self.is_flying, IS_FLYING), (self.tumbled, IS_TUMBLED),
            (self.locked, IS_LOCKED), (self.crashed, IS_CRASHED),
        )  # fmt: skip
        bits = 0
        for on, bit in states:
            if on:
                bits |= bit
        return bits
