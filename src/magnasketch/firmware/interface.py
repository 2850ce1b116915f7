"""The virtual Crazyflie's interface: the :class:`Vehicle` contract, and :class:`RadioInterface`,
what the radio reaches on it (setpoints, high-level commands, supervisor requests, parameters).

:class:`Vehicle` is every call the CRTP server (:mod:`magnasketch.crtp.server`) and the in-process
backend (:mod:`magnasketch.flight.simbackend`) make on a simulated drone;
:class:`magnasketch.sim.vehicle.VirtualCrazyflie` implements it (the kinematic test double in
``tests/doubles/standin.py`` too).

:class:`RadioInterface` is a mixin of the VirtualCrazyflie (it uses the vehicle's commander,
supervisor, parameter table and controllers). Setpoints and high-level commands travel through the
simulated radio (:class:`magnasketch.sim.transport.Radio`) and take effect when they arrive;
supervisor requests and parameters act at once. Board frame, SI units.

The contract includes the generic calls: any decoded setpoint (``setpoint``: velocity, hover,
z-distance, alt-hold, RPYT, manual, CPPM, as :mod:`magnasketch.firmware.commander` builds them)
and any high-level command (``hl_command``: trajectories, "with velocity" variants, linear go_to,
spiral) run on the vehicle's ``high_level`` commander (trajectory memory, definitions, group
mask), so the CRTP server calls them on every vehicle without probing.

High-level commands return 0, or ``errno.EBUSY`` when the supervisor does not let the motors run
(not armed with ``sim.motors_require_arming``, or locked): the firmware then refuses every
high-level command (``crtp_commander_high_level.c`` answers the packet with that error).
"""

from __future__ import annotations

import errno
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from magnasketch.firmware.commander import FULL_STATE, NULL, POSITION, Commander, Setpoint
from magnasketch.firmware.hl_planner import FLYING, LANDING
from magnasketch.firmware.params import ParamTable, mellinger_gains_from
from magnasketch.firmware.pid import ATT_PARAM, K_D, K_FF, K_I, K_P, gain
from magnasketch.firmware.supervisor import HL_ACTIVE, HL_DISABLED, HL_FINISHED, Supervisor

if TYPE_CHECKING:
    from magnasketch.config import Config
    from magnasketch.firmware.hl_commander import HighLevelCommander
    from magnasketch.firmware.pid import PositionController
    from magnasketch.sim.sensors import LighthouseEstimator
    from magnasketch.sim.transport import Radio

CONTROLLERS = {"pid": 1, "mellinger": 2}
"""``stabilizer.controller`` values."""
CONTROLLER_AUTO = 0
"""``stabilizer.controller`` = 0: auto-select, the PID controller (the firmware's default)."""


class Vehicle(Protocol):
    """A simulated Crazyflie as the CRTP server and the in-process backend drive it. Board frame
    (x right, y up, z up, m), SI units; the quaternion of a setpoint is scalar last."""

    cfg: Config
    status: str
    """How it is: starts with "crashed" after a crash, "landed" where the vehicle tells."""
    param_table: ParamTable
    """The firmware parameters: values, defaults and stored values (write with set_param)."""
    high_level: HighLevelCommander
    """The high-level commander: trajectory memory, definitions, group mask, its planner."""

    @property
    def t(self) -> float:
        """Simulation time (s)."""

    def advance(self, dt_s: float) -> None:
        """Run the vehicle for ``dt_s`` seconds of simulated time."""

    # ----- commander inputs -----
    def setpoint_full_state(self, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                            quat_xyzw: np.ndarray, rates_radps: np.ndarray) -> None:  # fmt: skip
        """A streamed full-state setpoint (m, m/s, m/s^2, quaternion, rad/s)."""

    def setpoint_position(self, x: float, y: float, z: float, yaw_deg: float) -> None:
        """A streamed position setpoint (m, deg)."""

    def setpoint_stop(self) -> None:
        """Motors off now."""

    def setpoint(self, sp: Setpoint) -> None:
        """Any streamed low-level setpoint, decoded (board frame, per-axis modes)."""

    def notify_setpoint_stop(self, remain_valid_ms: float = 0.0) -> None:
        """Streaming ends: priority goes back to the high-level commander."""

    def hl_takeoff(self, height_m: float, duration_s: float, yaw_rad: float | None = 0.0) -> int:
        """High-level take-off to the absolute height ``height_m`` (None yaw: keep it); the
        firmware's answer (0, or an errno)."""

    def hl_land(self, height_m: float, duration_s: float, yaw_rad: float | None = 0.0) -> int:
        """High-level landing to the absolute height ``height_m``, then motors off."""

    def hl_go_to(self, x: float, y: float, z: float, yaw_rad: float, duration_s: float,
                 relative: bool = False) -> int:  # fmt: skip
        """High-level move to a point (m, rad, s), absolute or relative to the current one."""

    def hl_start_trajectory(self, pieces: list[tuple[float, np.ndarray]]) -> int:
        """Start an uploaded piecewise polynomial (durations in s, (4, 8) coefficients)."""

    def hl_stop(self) -> int:
        """High-level stop: motors off where the high-level commander has the priority."""

    def hl_command(self, fn: Callable[[HighLevelCommander, float], object]) -> int:
        """Run ``fn(high_level, t)`` when the command arrives; 0, or ``EBUSY`` when blocked."""

    # ----- supervisor -----
    def arm(self, do_arm: bool) -> bool:
        """An arming (True) or disarming request; False if refused."""

    def crash_recovery(self) -> bool:
        """A crash-recovery request; True if the drone is recovered."""

    def emergency_stop(self) -> None:
        """Motors off (and, with a supervisor, locked until a reboot)."""

    def emergency_stop_watchdog(self) -> None:
        """Refresh the emergency-stop watchdog."""

    def supervisor_info(self) -> int:
        """``supervisor.info``: the bits of :mod:`magnasketch.firmware.supervisor`."""

    def reboot(self) -> None:
        """Restart the firmware (parameters back to their defaults, then the stored values)."""

    # ----- parameters -----
    def set_param(self, name: str, value: float) -> None:
        """Write a firmware parameter (KeyError for unknown names, ValueError out of range)."""

    def get_param(self, name: str) -> float:
        """A firmware parameter's value (KeyError for unknown names)."""

    # ----- telemetry -----
    def estimate(self) -> dict[str, float]:
        """The onboard log variables: ``stateEstimate.*``, ``kalman.*``, ``lighthouse.*``,
        ``pm.vbat`` (m, m/s, quaternion, m^2, V)."""

    def motors(self) -> np.ndarray:
        """(4,) motor commands in [0, 1] (M1..M4)."""

    def true_state(self) -> np.ndarray:
        """(13,) true state [r, q (scalar first), v, w]."""

    def contact(self) -> dict[str, object]:
        """``tip`` (x, y, z) of the stylus (m), ``normal_force_N``, ``inking`` (bool)."""

    def log_row(self, mode: str) -> list[float]:
        """One :data:`magnasketch.flightlog.FLIGHTLOG_HEADER` row for the current instant."""

    def render_png(self, path: str | Path) -> None:
        """Write the ink on the board as a PNG."""


class RadioInterface:
    """Commander inputs, high-level commands, supervisor requests and parameters."""

    commander: Commander
    supervisor: Supervisor
    param_table: ParamTable
    radio: Radio
    poscon: PositionController
    estimator: LighthouseEstimator
    controller: str
    mel_gains: np.ndarray
    att_gains: np.ndarray
    yaw_max_delta_deg: float
    t: float  # simulation time (s), a property of the vehicle

    def _reset_controllers(self) -> None:  # provided by the vehicle
        raise NotImplementedError

    @property
    def high_level(self) -> HighLevelCommander:
        """The high-level commander (trajectory memory, definitions, group mask)."""
        return self.commander.hl

    # ----- low-level setpoints -----
    def _send(self, fn: Callable[[], object], streamed: bool = False) -> None:
        self.radio.send(self.t, fn, streamed)

    def setpoint_full_state(self, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                            quat_xyzw: np.ndarray, rates_radps: np.ndarray) -> None:  # fmt: skip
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

    def setpoint(self, sp: Setpoint) -> None:
        """Any streamed low-level setpoint (velocity, hover, z-distance, ...: see
        :mod:`magnasketch.firmware.commander`), values as decoded onboard, board frame."""
        self._send(lambda: self.commander.set_lowlevel(sp, self.t), streamed=True)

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
        goal = np.array([x, y, z], float)
        return self._hl(
            lambda: self.commander.planner.go_to(goal, yaw_rad, duration_s, self.t, relative)
        )

    def hl_start_trajectory(self, pieces: list[tuple[float, np.ndarray]]) -> int:
        """Start an uploaded piecewise-polynomial trajectory (board frame, absolute)."""
        return self._hl(lambda: self.commander.planner.start_trajectory(pieces, self.t))

    def hl_stop(self) -> int:
        """High-level stop: the planner asks for motors off."""
        return self._hl(lambda: self.commander.planner.stop())

    def hl_command(self, fn: Callable[[HighLevelCommander, float], object]) -> int:
        """Any high-level command: ``fn(hl, t)`` runs on the high-level commander of the drone
        when it arrives (0, or ``EBUSY`` when the supervisor blocks high-level commands)."""
        return self._hl(lambda: fn(self.commander.hl, self.t))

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
        planner = self.commander.planner
        bits = self.supervisor.info()
        if planner.state in (FLYING, LANDING):
            bits |= HL_ACTIVE
        if planner.trajectory_finished(self.t):
            bits |= HL_FINISHED
        if planner.disabled:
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
        if name == "stabilizer.controller" and int(value) not in (CONTROLLER_AUTO,
                                                                  *CONTROLLERS.values()):  # fmt: skip
            raise ValueError("stabilizer.controller: the simulator has 0 (auto: PID), 1 (PID) "
                             "and 2 (Mellinger)")  # fmt: skip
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
        """Make the controllers use the parameter table: ``stabilizer.controller``, the position
        and velocity PIDs (``posCtlPid.*``, ``velCtlPid.*``: gains, thrust base and minimum, tilt
        and velocity limits), the attitude and rate PIDs (``pid_attitude.*``, ``pid_rate.*``) and
        the Mellinger gains (``ctrlMel.*``). Roll, pitch and yaw of the attitude and of the rate
        loop are six PIDs with their own kp, ki, kd and kff, as in ``attitude_pid_controller.c``;
        the high-level commander's defaults (``hlCommander.vtoff`` / ``vland`` / ``groupmask``)."""
        values = self.param_table.values
        by_id = {i: name for name, i in CONTROLLERS.items()} | {CONTROLLER_AUTO: "pid"}
        self.controller = by_id[int(values["stabilizer.controller"])]
        pid = self.poscon
        for a, p in (("x", pid.px), ("y", pid.py), ("z", pid.pz)):
            p.kp, p.ki, p.kd = (values[f"posCtlPid.{a}K{k}"] for k in "pid")
            p.kff = values[f"posCtlPid.{a}Kff"]
        for a, p in (("vx", pid.vx), ("vy", pid.vy), ("vz", pid.vz)):
            p.kp, p.ki, p.kd, p.kff = (values[f"velCtlPid.{a}K{k}"] for k in ("p", "i", "d", "FF"))
        pid.thrust_base = values["posCtlPid.thrustBase"]
        pid.thrust_min = values["posCtlPid.thrustMin"]
        r_lim, p_lim = values["posCtlPid.rLimit"], values["posCtlPid.pLimit"]
        pid.vx.output_limit, pid.vy.output_limit = p_lim * 1.1, r_lim * 1.1  # pitch <- vx
        pid.rp_limit = max(r_lim, p_lim)
        pid.px.output_limit = values["posCtlPid.xVelMax"] * 1.1
        pid.py.output_limit = values["posCtlPid.yVelMax"] * 1.1
        pid.pz.output_limit = max(values["posCtlPid.zVelMax"], 0.5) * 1.1
        g = self.att_gains  # each of the six attitude / rate PIDs has its own gains
        for i, prefix in enumerate(ATT_PARAM):
            for k, suffix in ((K_P, "kp"), (K_I, "ki"), (K_D, "kd"), (K_FF, "kff")):
                g[gain(i, k)] = values[f"{prefix}_{suffix}"]
        self.yaw_max_delta_deg = values["pid_attitude.yawMaxDelta"]
        self.mel_gains[:] = mellinger_gains_from(values)
        hl = self.commander.hl
        hl.takeoff_velocity = values["hlCommander.vtoff"]
        hl.landing_velocity = values["hlCommander.vland"]
        hl.group_mask = int(values["hlCommander.groupmask"])
