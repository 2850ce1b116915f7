"""What the radio reaches on the virtual Crazyflie: setpoints, high-level commands, supervisor
requests and parameters.

A mixin of :class:`magnasketch.sim.vehicle.VirtualCrazyflie` (it uses the vehicle's commander,
supervisor, parameter table and controllers). Setpoints and high-level commands travel through the
simulated radio (:class:`magnasketch.sim.transport.Radio`) and take effect when they arrive;
supervisor requests and parameters act at once. Board frame, SI units.

High-level commands return 0, or ``errno.EBUSY`` when the supervisor does not let the motors run
(not armed with ``sim.motors_require_arming``, or locked): the firmware then refuses every
high-level command (``crtp_commander_high_level.c`` answers the packet with that error).
"""

from __future__ import annotations

import errno
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from magnasketch.firmware.commander import FULL_STATE, NULL, POSITION, Commander, Setpoint
from magnasketch.firmware.params import ParamTable, mellinger_gains_from
from magnasketch.firmware.planner import FLYING, LANDING
from magnasketch.firmware.supervisor import HL_ACTIVE, HL_DISABLED, HL_FINISHED, Supervisor

if TYPE_CHECKING:
    from magnasketch.firmware.pid import PositionController
    from magnasketch.sim.sensors import LighthouseEstimator
    from magnasketch.sim.transport import Radio

CONTROLLERS = {"pid": 1, "mellinger": 2}
"""``stabilizer.controller`` values."""


class RadioInterface:
    """Commander inputs, high-level commands, supervisor requests and parameters."""

    commander: Commander
    supervisor: Supervisor
    param_table: ParamTable
    radio: Radio
    poscon: PositionController
    estimator: LighthouseEstimator
    controller: str
    mel_g: np.ndarray
    t: float  # simulation time (s), a property of the vehicle

    def _reset_controllers(self) -> None:  # provided by the vehicle
        raise NotImplementedError

    # ----- low-level setpoints -----
    def _send(self, fn: Callable[[], object], streamed: bool = False) -> None:
        self.radio.send(self.t, fn, streamed)

    def setpoint_full_state(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        acc: np.ndarray,
        quat_xyzw: np.ndarray,
        rates_radps: np.ndarray,
    ) -> None:
        """A streamed full-state setpoint (values as decoded onboard, see quantize_full_state)."""
        sp = Setpoint(FULL_STATE, pos, vel, acc, quat=quat_xyzw, rates=rates_radps)
        self._send(lambda: self.commander.set_lowlevel(sp, self.t), streamed=True)

    def setpoint_position(self, x: float, y: float, z: float, yaw_deg: float) -> None:
        """A streamed position setpoint (m, deg)."""
        sp = Setpoint(POSITION, np.array([x, y, z], float), yaw=math.radians(yaw_deg))
        self._send(lambda: self.commander.set_lowlevel(sp, self.t), streamed=True)

    def setpoint_stop(self) -> None:
        """The stop setpoint: motors off immediately (a drone in the air falls)."""
        self._send(lambda: self.commander.set_lowlevel(Setpoint(NULL), self.t))

    def notify_setpoint_stop(self, remain_valid_ms: float = 0.0) -> None:
        """Streaming stops: hand priority back to the high-level commander."""
        self._send(lambda: self.commander.notify_setpoint_stop(remain_valid_ms, self.t))

    # ----- high-level commander -----
    def _hl(self, fn: Callable[[], object]) -> int:
        """Send a high-level command unless the supervisor blocks them (then EBUSY); a command
        arriving (after the radio latency) while blocked is dropped."""
        if not self.supervisor.can_fly:
            return errno.EBUSY

        def arrive() -> None:
            if self.supervisor.can_fly:
                fn()

        self._send(arrive)
        return 0

    def hl_takeoff(self, height_m: float, duration_s: float, yaw_rad: float | None = 0.0) -> int:
        """High-level take-off to absolute ``height_m`` (board frame z) in ``duration_s``, turning
        to ``yaw_rad`` (None: keep the current yaw; 0.0 is what cflib sends by default)."""
        return self._hl(lambda: self.commander.planner.takeoff(height_m, duration_s, self.t,
                                                               yaw_rad))  # fmt: skip

    def hl_land(self, height_m: float, duration_s: float, yaw_rad: float | None = 0.0) -> int:
        """High-level landing to absolute ``height_m`` turning to ``yaw_rad`` (None: keep the
        current yaw), then motors off."""
        return self._hl(lambda: self.commander.planner.land(height_m, duration_s, self.t,
                                                            yaw_rad))  # fmt: skip

    def hl_go_to(
        self,
        x: float,
        y: float,
        z: float,
        yaw_rad: float,
        duration_s: float,
        relative: bool = False,
    ) -> int:
        """High-level go_to (m, rad, s)."""
        return self._hl(
            lambda: self.commander.planner.go_to(x, y, z, yaw_rad, duration_s, self.t, relative)
        )

    def hl_start_trajectory(self, pieces: list[tuple[float, np.ndarray]]) -> int:
        """Start an uploaded piecewise-polynomial trajectory (board frame, absolute)."""
        return self._hl(lambda: self.commander.planner.start_trajectory(pieces, self.t))

    def hl_stop(self) -> int:
        """High-level stop: the planner asks for motors off."""
        return self._hl(lambda: self.commander.planner.stop())

    # ----- supervisor -----
    def arm(self, do_arm: bool) -> bool:
        """An arming (True) or disarming request; False if refused (arming is accepted only in
        "pre-flight checks passed": not locked, not already flying)."""
        return self.supervisor.request_arming(bool(do_arm))

    def crash_recovery(self) -> bool:
        """A crash-recovery request: recovered only if not crashed (a crash here locks the drone
        until a reboot)."""
        return not self.supervisor.crashed

    def emergency_stop(self) -> None:
        """Emergency stop: motors off at the next frame and locked until a reboot."""
        self.supervisor.emergency_stop()

    def emergency_stop_watchdog(self) -> None:
        """Refresh the emergency-stop watchdog (from the first refresh on, 1 s without one stops
        the motors and locks the drone)."""
        self.supervisor.refresh_estop_watchdog(self.t)

    def supervisor_info(self) -> int:
        """``supervisor.info``: the supervisor bits and the high-level commander's."""
        pl = self.commander.planner
        bits = self.supervisor.info()
        if pl.state in (FLYING, LANDING):
            bits |= HL_ACTIVE
        if pl.trajectory_finished(self.t):
            bits |= HL_FINISHED
        if pl.disabled:
            bits |= HL_DISABLED
        return bits

    # ----- parameters -----
    @property
    def params(self) -> dict[str, float]:
        """The current parameter values (read-only view: write with :meth:`set_param`)."""
        return dict(self.param_table.values)

    def set_param(self, name: str, value: float) -> None:
        """Set a firmware parameter (KeyError for unknown names, ValueError out of range)."""
        if name not in self.param_table:
            raise KeyError(f"unknown parameter {name}")
        if name == "stabilizer.controller" and int(value) not in CONTROLLERS.values():
            raise ValueError("stabilizer.controller must be 1 (PID) or 2 (Mellinger)")
        v = self.param_table.set(name, value)
        if name == "kalman.resetEstimation" and v != 0:
            self.estimator.reset()
            self.param_table.set(name, 0)
        elif name == "stabilizer.stop" and v != 0:
            self.supervisor.emergency_stop()
        elif name == "stabilizer.controller":
            self._apply_params()
            self._reset_controllers()
        else:
            self._apply_params()

    def get_param(self, name: str) -> float:
        """Read a firmware parameter (KeyError for unknown names)."""
        return self.param_table.get(name)

    def _apply_params(self) -> None:
        """Make the controllers use the parameter table."""
        v = self.param_table.values
        self.controller = {i: n for n, i in CONTROLLERS.items()}[int(v["stabilizer.controller"])]
        pc = self.poscon
        pc.px.kp, pc.px.ki = v["posCtlPid.xKp"], v["posCtlPid.xKi"]
        pc.py.kp, pc.py.ki = v["posCtlPid.yKp"], v["posCtlPid.yKi"]
        pc.pz.kp, pc.pz.ki = v["posCtlPid.zKp"], v["posCtlPid.zKi"]
        pc.thrust_base, pc.thrust_min = v["posCtlPid.thrustBase"], v["posCtlPid.thrustMin"]
        self.mel_g[:] = mellinger_gains_from(v)
