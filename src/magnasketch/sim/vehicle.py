"""The virtual Crazyflie: firmware + 1 kHz physics + Lighthouse-like estimate + ink board.

Interface (:class:`magnasketch.firmware.interface.Vehicle`, used by the flight sequence through the
in-process flight backend and the CRTP-over-UDP ``sim-server``, plus the simulator's own calls)::

    cf = VirtualCrazyflie(cfg, seed=0, controller="pid", noise="lighthouse", truth=None,
                          board_offset_m=0.0, start_xy=(0.0, 0.0))
    cf.advance(dt_s)                      # run firmware + physics for dt_s (multiple of 1 ms)
    cf.t                                  # simulation time (s)
    cf.setpoint_full_state(pos, vel, acc, quat_xyzw, rates_radps)   # values as decoded onboard
    cf.setpoint_position(x, y, z, yaw_deg)
    cf.setpoint_stop(); cf.notify_setpoint_stop(remain_valid_ms)
    cf.hl_takeoff(height_m, duration_s, yaw_rad=0.0); cf.hl_land(height_m, duration_s, yaw_rad=0.0)
    cf.hl_go_to(x, y, z, yaw_rad, duration_s, relative=False); cf.hl_stop()
                                          # hl_*: 0, or errno.EBUSY when the supervisor refuses
    cf.arm(do_arm) -> bool; cf.crash_recovery() -> bool; cf.supervisor_info() -> int (bits)
    cf.emergency_stop(); cf.emergency_stop_watchdog(); cf.reboot()
    cf.set_param(name, value); cf.get_param(name)   # the firmware parameter table, see
    cf.param_table                                   # magnasketch.firmware.params
    cf.estimate() -> dict  (stateEstimate.*, kalman variances, pm.vbat: see sim.telemetry)
    cf.motors() -> (4,) PWM ratios in [0, 1];  cf.true_state() -> (13,) [r, q (wxyz), v, w]
    cf.contact() -> dict(tip=(x, y, z), normal_force_N=..., inking=bool)
    cf.crashed, cf.status;  cf.render_png(path);  cf.log_row(mode) -> FLIGHTLOG_HEADER row
    cf.abort(status)                      # end the flight (motors off), e.g. a sequence's failure
    cf.floor_z                            # CoM height of the drone standing on the (real) board

Extra keyword: ``ink_extent=(xmin, xmax, ymin, ymax)`` (m) for the ink image; by default the board
of ``cfg.board`` centred on the origin. Commands arriving through the simulated radio take effect
at the next 10 ms firmware frame (plus ``sim.radio_latency_s``/``radio_jitter_s``; streamed
setpoints are lost with probability ``sim.radio_loss``). Crash rules: tilt beyond
``sim.crash_tilt_deg``, board normal force beyond ``sim.crash_normal_force_N``, landing gear
hitting the board faster than ``sim.crash_speed_mps``, hitting the room (``sim.room_min/max_m``); after
a crash the motors stay off and ``status`` says why.

The supervisor (:mod:`magnasketch.firmware.supervisor`) runs every 10 ms: with
``sim.motors_require_arming`` the drone must be armed (:meth:`arm`) before its motors run (setpoints
are zeroed, high-level commands refused with ``EBUSY``), else it arms itself. A crash, a tumble,
the commander watchdog's shut-down in flight, an emergency stop or the emergency-stop watchdog
lock it (motors off, every command ignored) until :meth:`reboot`. Parameters written with
:meth:`set_param` change what the controllers use (``stabilizer.controller``, ``ctrlMel.*`` the
Mellinger gains, ``posCtlPid.*`` / ``velCtlPid.*`` / ``pid_attitude.*`` / ``pid_rate.*`` the PIDs':
see :meth:`RadioInterface._apply_params`).

:func:`quantize_full_state` (from :mod:`magnasketch.crtp.codec`) applies what the radio does to a
full-state setpoint (int16 of mm, mm/s, mm/s^2 and mrad/s, truncated; the quaternion through
cflib's 32-bit compression).

Everything is in the board frame (x right, y up, z up, m; z = 0 is "stylus tip just touches the
board" for a level drone). The ground (:mod:`magnasketch.sim.world`): the board where it lies, a
take-off pad, the floor; the drone stands on its legs, its CoM ``sim.floor_z_m`` above the surface
under it (a kinematic floor holds it while the thrust is below its weight). After a crash it lies
on its back where it fell until :meth:`reboot`. Motor commands reach the plant through the
firmware's power distribution and the motor curve of :mod:`magnasketch.firmware.power`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from magnasketch.board import map_prior
from magnasketch.config import Config
from magnasketch.config.model import ModelParams
from magnasketch.errors import UserError
from magnasketch.firmware.commander import (
    NULL,
    Commander,
    Setpoint,
)
from magnasketch.firmware.controller_modes import N_MEL_SP, mellinger_inputs, pid_inputs
from magnasketch.firmware.hl_planner import IDLE
from magnasketch.firmware.interface import CONTROLLERS, RadioInterface
from magnasketch.firmware.mellinger import N_MEL_STATE, mellinger_reset
from magnasketch.firmware.params import ParamTable, default_values, mellinger_gains_from
from magnasketch.firmware.pid import N_ATT_STATE, PositionController, attitude_gains
from magnasketch.firmware.power import hover_pwm, motor_params
from magnasketch.firmware.stabilizer import (
    C_EST,
    C_PITCH,
    C_RATE_MODE,
    C_RATE_PITCH,
    C_RATE_ROLL,
    C_ROLL,
    C_SP,
    C_THRUST,
    C_XYABS,
    C_YAW,
    F_CRASH_FLOOR,
    MODE_MELLINGER,
    MODE_OFF,
    MODE_PID,
    N_CMD,
    N_OUT,
    O_GAP,
    O_NORMAL,
    O_TIPX,
    O_TIPY,
    run_ticks,
)
from magnasketch.firmware.supervisor import CRASHED, Supervisor
from magnasketch.model.params import BOARD_Z, GRAV, KT, MAG_F0, MASS, pack
from magnasketch.sim.inkboard import InkBoard
from magnasketch.sim.sensors import LighthouseEstimator
from magnasketch.sim.telemetry import VehicleTelemetry
from magnasketch.sim.transport import Radio, quantize_full_state
from magnasketch.sim.world import STEP_UP_CRASH_M, World, specific_force

__all__ = ["VirtualCrazyflie", "quantize_full_state", "CONTROLLERS"]

FRAME_HZ = 100.0


class VirtualCrazyflie(VehicleTelemetry, RadioInterface):
    """A simulated Crazyflie standing on the board at ``start_xy`` (see the module doc)."""

    def __init__(
        self,
        cfg: Config,
        *,
        seed: int = 0,
        controller: str = "pid",
        noise: str = "lighthouse",
        truth: ModelParams | None = None,
        board_offset_m: float = 0.0,
        start_xy: tuple[float, float] = (0.0, 0.0),
        ink_extent: tuple[float, float, float, float] | None = None,
    ) -> None:
        if controller not in CONTROLLERS:
            raise UserError(f"unknown controller {controller!r}: choose pid or mellinger")
        sim_cfg = cfg.sim
        self.cfg = cfg
        self.model = truth if truth is not None else cfg.model
        self.plant = pack(self.model, board_offset_m)
        self.board_offset_m = float(board_offset_m)
        self.h = 1.0 / sim_cfg.physics_hz
        ticks = sim_cfg.physics_hz / FRAME_HZ
        if abs(ticks - round(ticks)) > 1e-9 or round(ticks) % 2:
            raise UserError("sim.physics_hz must be an even multiple of 100 Hz (e.g. 1000)")
        self.ticks_per_frame = int(round(ticks))
        self.rng = np.random.default_rng(seed)
        self.tick = 0
        self.x = np.zeros(13)
        self.floor_z = sim_cfg.floor_z_m + self.board_offset_m  # the drone stands on the real board
        self.world = World(cfg, self.board_offset_m, start_xy)
        self._plane0 = self.plant[BOARD_Z] - self.board_offset_m  # the tip's plane at height 0
        self._mag0 = float(self.plant[MAG_F0])
        self._ground = self.world.stand_z(*start_xy)
        self._at_rest = False  # crashed: lying upside down where it fell
        self.x[0], self.x[1], self.x[2], self.x[3] = start_xy[0], start_xy[1], self._ground, 1.0
        self.controller = controller
        self.commander = Commander(lock_on_watchdog=False)
        self.estimator = LighthouseEstimator(
            sim_cfg, noise, self.rng, 1.0 / FRAME_HZ, (cfg.board.width_m, cfg.board.height_m),
            cfg.flight.board_grid, map_prior(cfg.flight),
        )  # fmt: skip
        self.poscon = PositionController(sim_cfg, FRAME_HZ)
        self.att_gains = attitude_gains(sim_cfg)
        self.att_state = np.zeros(N_ATT_STATE)
        weight = float(self.plant[MASS] * self.plant[GRAV])
        self.param_table = ParamTable(default_values(
            sim_cfg, CONTROLLERS[controller], float(self.plant[MASS]),
            hover_pwm(sim_cfg, self.model.kt_N, weight) / weight,
        ))  # fmt: skip
        self.mel_gains = mellinger_gains_from(self.param_table.values)
        self._apply_params()
        self.mel_state = np.zeros(N_MEL_STATE)
        mellinger_reset(self.mel_state)
        self.motor_curve = motor_params(sim_cfg, self.model.kt_N)
        self.pwm = np.zeros(4)
        self.u = np.zeros(4)
        self.cmd = np.zeros(N_CMD)
        self.mode = MODE_OFF
        self._prev_mode: tuple[str, ...] | None = None
        self._yaw_des = 0.0
        self.sp = Setpoint(NULL)
        self._out = np.zeros((self.ticks_per_frame, N_OUT))
        self._last_contact = np.zeros(N_OUT)
        self.radio = Radio(sim_cfg, self.rng)
        self._motor_on_s = 0.0
        self._motors_ran = False
        self.start_xy = (float(start_xy[0]), float(start_xy[1]))
        self.supervisor = Supervisor(sim_cfg.motors_require_arming, self.param_table.get)
        self.supervisor.boot(0.0)
        self.crashed = False
        self.status = "ok"
        self.max_normal_N = 0.0
        self.board = InkBoard.for_config(cfg, ink_extent)
        pos, vel = self.estimator.update(self.x[0:3], self.x[7:10])
        self.commander.tell_state(pos, vel, self._yaw_true())
        self._surface_under(start_xy[0], start_xy[1])
        self._last_contact[:] = self._contact_now()

    # ------------------------------------------------------------------ the ground
    def stand_z(self, x: float, y: float) -> float:
        """CoM height (board frame, m) of the drone standing level at (x, y): on the board, the
        take-off pad or the floor (:class:`magnasketch.sim.world.World`)."""
        return self.world.stand_z(x, y)

    def _surface_under(self, tip_x: float, tip_y: float) -> float:
        """The stylus meets the surface under its tip (its height returned; the board's when it
        is the board); only the board pulls the magnet."""
        on_board = self.world.what(tip_x, tip_y) == "board"
        z = self.board_offset_m if on_board else self.world.surface_z(tip_x, tip_y)
        self.plant[BOARD_Z] = self._plane0 + z
        self.plant[MAG_F0] = self._mag0 if on_board else 0.0
        return z

    # ------------------------------------------------------------------ time
    @property
    def t(self) -> float:
        """Simulation time (s)."""
        return self.tick * self.h

    def advance(self, dt_s: float) -> None:
        """Run the firmware and the physics for ``dt_s`` seconds (rounded to whole ticks)."""
        n = int(round(dt_s / self.h))
        while n > 0:
            phase = self.tick % self.ticks_per_frame
            if phase == 0:
                self._frame()
            k = min(n, self.ticks_per_frame - phase)
            self._run(k)
            n -= k

    def _run(self, k: int) -> None:
        sim_cfg = self.cfg.sim
        if self._at_rest:  # a crashed drone lies still until a reboot
            self.tick += k
            return
        ground = self.world.stand_z(float(self.x[0]), float(self.x[1]))
        if ground > self.x[2] + STEP_UP_CRASH_M and not self.crashed:
            self._crash(f"ran into the edge of the {self.world.what(self.x[0], self.x[1])}")
            return
        self._ground = ground
        tip_surface = self._surface_under(float(self._last_contact[O_TIPX]),
                                          float(self._last_contact[O_TIPY]))  # fmt: skip
        noise = (
            self.rng.normal(0.0, sim_cfg.gyro_noise_radps, (k, 3))
            if self.estimator.on and sim_cfg.gyro_noise_radps > 0
            else np.zeros((k, 3))
        )
        out = self._out[:k]
        mode = MODE_OFF if self.crashed else self.mode
        self.x, flags = run_ticks(
            self.x, self.plant, self.h, k, self.tick, mode, self.cmd, self.att_gains,
            self.att_state, self.mel_gains, self.mel_state, self.motor_curve, sim_cfg.motor_tau_s,
            self.pwm, self.u, noise, self.estimator.attitude_error, self._ground,
            sim_cfg.crash_speed_mps, out,
        )  # fmt: skip
        self.tick += k
        if self.pwm.any():
            self._motor_on_s += k * self.h
            self._motors_ran = True
        if tip_surface != self.board_offset_m:  # only the board takes ink
            out[:, O_GAP] = self.world.gap_to_board(out[:, O_GAP], tip_surface, sim_cfg.ink_gap_m)
        self.board.add(out[:, O_TIPX], out[:, O_TIPY], out[:, O_GAP])
        self._last_contact[:] = out[k - 1]
        self.max_normal_N = max(self.max_normal_N, float(out[:, O_NORMAL].max()))
        if not self.crashed:
            self._check_crash(flags, float(out[:, O_NORMAL].max()))

    def _check_crash(self, flags: int, normal: float) -> None:
        sim_cfg = self.cfg.sim
        reason = ""
        if flags & F_CRASH_FLOOR:
            reason = f"hit the {self.world.what(self.x[0], self.x[1])} too fast (landing gear)"
        elif normal > sim_cfg.crash_normal_force_N:
            reason = f"hit the board hard ({normal:.1f} N)"
        elif self.tilt_deg() > sim_cfg.crash_tilt_deg:
            reason = f"flipped (tilt {self.tilt_deg():.0f} deg)"
        elif not self._in_room(self.x[0:3]):
            reason = "hit the room's walls or ceiling"
        elif not np.all(np.isfinite(self.x)):
            reason = "numerical blow-up"
        if reason:
            self._crash(reason)

    def _crash(self, reason: str) -> None:
        """The flight ends in a crash: motors off, and the drone comes to rest upside down on the
        surface below (the firmware's supervisor then sees it tumbled)."""
        self.crashed = True
        self.status = f"crashed: {reason} at t = {self.t:.2f} s"
        self.pwm[:] = 0.0
        self.u[:] = 0.0
        self.x = self.world.on_its_back(self.x, self.cfg.sim, self.start_xy)
        self._ground = float(self.x[2])
        self._at_rest = True

    def abort(self, status: str) -> None:
        """End the flight here: motors off from now on (the supervisor locked), ``status`` as
        given."""
        self.crashed = True
        self.status = status
        self.pwm[:] = 0.0
        self.supervisor.lock("abort")
        self.commander.locked = True

    # ------------------------------------------------------------------ firmware frame (100 Hz)
    def _frame(self) -> None:
        t = self.t
        self.radio.deliver(t)
        pos, vel = self.estimator.update(self.x[0:3], self.x[7:10])
        yaw = self._yaw_true()
        self.commander.tell_state(pos, vel, yaw)
        sp = self.commander.step(t)
        self._supervise(t, sp)
        if not self.supervisor.can_fly:
            sp = Setpoint(NULL)  # supervisorOverrideSetpoint: motors off
        self.sp = sp

        changed = sp.mode != self._prev_mode
        self._prev_mode = sp.mode
        if sp.is_null or self.crashed:
            self.mode = MODE_OFF
            self._reset_controllers()
            self._yaw_des = math.degrees(yaw)
            return
        if changed and self.cfg.sim.pid_reset_on_mode_change:
            self._reset_controllers()
        if self.controller == "pid":
            self._pid_frame(sp, pos, vel, yaw)
        else:
            self._mellinger_frame(sp, pos, vel, yaw)

    def _supervise(self, t: float, sp: Setpoint) -> None:
        """The supervisor's step, with what the firmware feeds it; a lock reaches the commander."""
        sup, cmd = self.supervisor, self.commander
        thrust_g = float(self.plant[KT] * self.u.sum() / (self.plant[MASS] * self.plant[GRAV]))
        acc_z, acc_norm, free_fall = specific_force(thrust_g, self.x, self._ground)
        was = sup.locked
        sup.update(t, self._motors_ran, acc_z, free_fall, t - cmd.stamp, cmd.wdt_shutdown,
                   acc_norm)  # fmt: skip
        self._motors_ran = False
        if not sup.can_fly and cmd.planner.state != IDLE and not cmd.planner.disabled:
            cmd.planner.stop()  # crtpCommanderBlock: a plan in flight ends when it cannot fly
        if sup.state == CRASHED and self.status == "ok":
            self.status = f"crashed: tumbled (the supervisor) at t = {t:.2f} s"
        elif sup.state != CRASHED and not self.crashed and self.status.startswith("crashed"):
            self.status = "ok"  # recovered
        if sup.locked and not was:
            cmd.locked = True
            cmd.planner.stop()
            if self.status == "ok":
                why = {
                    "watchdog": "no setpoint for 2 s while flying (watchdog)",
                    "tumbled": "tumbled",
                }.get(sup.lock_reason, sup.lock_reason)
                self.status = f"locked: {why} at t = {t:.2f} s"

    def _reset_controllers(self) -> None:
        self.poscon.reset()
        self.att_state[:] = 0.0
        mellinger_reset(self.mel_state)

    def _pid_frame(self, sp: Setpoint, pos: np.ndarray, vel: np.ndarray, yaw: float) -> None:
        self.mode = MODE_PID
        thrust, roll, pitch, self._yaw_des, rate_mode, roll_rate, pitch_rate = pid_inputs(
            self.poscon, sp, pos, vel, yaw, self._yaw_des, 1.0 / FRAME_HZ, self.yaw_max_delta_deg
        )
        if thrust <= 0:  # zero thrust: the PID starts again, the yaw from where it points
            self._reset_controllers()
            self._yaw_des = math.degrees(yaw)
        c = self.cmd
        c[C_ROLL], c[C_PITCH], c[C_YAW], c[C_THRUST] = roll, pitch, self._yaw_des, thrust
        c[C_RATE_MODE], c[C_RATE_ROLL], c[C_RATE_PITCH] = rate_mode, roll_rate, pitch_rate

    def _mellinger_frame(self, sp: Setpoint, pos: np.ndarray, vel: np.ndarray, yaw: float) -> None:
        self.mode = MODE_MELLINGER
        c = self.cmd
        c[C_SP : C_SP + N_MEL_SP], branch = mellinger_inputs(sp, yaw)
        c[C_EST : C_EST + 3] = pos
        c[C_EST + 3 : C_EST + 6] = vel
        c[C_XYABS] = float(branch)

    def render_png(self, path: str | Path) -> None:
        """Write the ink on the board as a PNG (see :class:`magnasketch.sim.inkboard.InkBoard`)."""
        self.board.render_png(path)

    def _in_room(self, pos: np.ndarray) -> bool:
        """Is the board-frame position ``pos`` (m) inside the room the virtual drone flies in?"""
        sim_cfg = self.cfg.sim
        p = np.asarray(pos, float)
        return bool(np.all(p >= sim_cfg.room_min_m) and np.all(p <= sim_cfg.room_max_m))

    def swap_battery(self) -> None:
        """A charged battery in place of the flown one: full charge (no motor time counted) and
        the power cycle a swap is (:meth:`reboot`). Only on the ground."""
        if self.pwm.any():
            raise RuntimeError("swap_battery with the motors running")
        self.reboot()
        self._motor_on_s = 0.0

    # ------------------------------------------------------------------ reboot
    def reboot(self) -> None:
        """Power-cycle the drone: motors off, standing level on the board where it is (at its
        start if it is outside the room), the firmware from scratch (supervisor
        unlocked, commander and planner idle, controllers and estimator reset, parameters at their
        defaults and then the stored ones, commands in flight lost). The clock and the ink stay."""
        sim_cfg = self.cfg.sim
        xy = self.x[0:2].copy()
        if not np.all(np.isfinite(self.x)) or not self._in_room([*xy, 0.0]):
            xy = np.array(self.start_xy)
        yaw = self._yaw_true() if np.all(np.isfinite(self.x[3:7])) else 0.0
        if self._at_rest:  # picked up from where it lay, put back on its legs
            yaw = 2 * math.atan2(self.x[5], self.x[4])
        self._at_rest = False
        self.x = np.zeros(13)
        self.x[0:2], self.x[2] = xy, self.world.stand_z(float(xy[0]), float(xy[1]))
        self._ground = float(self.x[2])
        self.x[3], self.x[6] = math.cos(yaw / 2), math.sin(yaw / 2)
        self.pwm[:] = 0.0
        self.u[:] = 0.0
        self.mode = MODE_OFF
        self._prev_mode = None
        self.sp = Setpoint(NULL)
        self.crashed = False
        self.status = "ok"
        self.radio = Radio(sim_cfg, self.rng)
        self.commander = Commander(lock_on_watchdog=False)
        self.supervisor = Supervisor(sim_cfg.motors_require_arming, self.param_table.get)
        self.supervisor.boot(self.t)
        self.param_table.reboot()
        self._apply_params()
        self._reset_controllers()
        self.estimator.reset()
        pos, vel = self.estimator.update(self.x[0:3], self.x[7:10])
        self.commander.tell_state(pos, vel, self._yaw_true())
        self._last_contact[:] = self._contact_now()
