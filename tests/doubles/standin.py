"""TEST DOUBLE: a kinematic stand-in for ``magnasketch.sim.vehicle.VirtualCrazyflie``.

The same interface (:class:`magnasketch.firmware.interface.Vehicle`), much simpler inside: a
critically damped point mass tracking the commanded position (velocity and acceleration fed
forward), a high-level planner moving along min-jerk segments, the firmware's priority rules
between low-level and high-level setpoints (as strict as the real one: a high-level commander
without a plan cuts the motors), the setpoint watchdog, Kalman variances that settle after a
reset, a Lighthouse deck with both base stations in view, a sagging battery, an ink trace and the
firmware's parameter table; ``setpoint`` flies any decoded setpoint's position and velocity axes
and ``hl_command`` runs the firmware's high-level commander (uploaded trajectories, spirals...)
on the same point mass. It needs no arming: the supervisor bits say "armed, can fly" (with
"flying" while airborne, "high-level commander active" while it has a plan), an emergency stop cuts
the motors, a reboot only resets the parameters. The floor is the board surface (z = 0, board
frame): the drone takes off from and lands on the board. It exists so the flight sequence, the
CRTP server and the cflib backend can be tested fast and deterministically; it is no physics model.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from magnasketch.config import Config
from magnasketch.firmware.commander import ABS, OFF, VEL, Setpoint
from magnasketch.firmware.hl_commander import HighLevelCommander
from magnasketch.firmware.hl_planner import IDLE, Planner
from magnasketch.firmware.params import ParamTable, default_values
from magnasketch.firmware.supervisor import (
    AUTO_ARM,
    CAN_BE_ARMED,
    CAN_FLY,
    HL_ACTIVE,
    IS_ARMED,
    IS_FLYING,
)
from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES

_WATCHDOG_LEVEL_S = 0.5
_WATCHDOG_STOP_S = 2.0
_AIRBORNE_M = 0.003  # above the board: "flying" in the supervisor bits
_READY = CAN_BE_ARMED | IS_ARMED | AUTO_ARM | CAN_FLY


class _Segment:
    """A min-jerk move from p0 to p1 (board frame, m) starting at t0 lasting ``dur`` s."""

    def __init__(self, p0: np.ndarray, p1: np.ndarray, t0: float, dur: float, kind: str) -> None:
        self.p0, self.p1, self.t0, self.dur, self.kind = p0, p1, t0, max(dur, 1e-3), kind

    def eval(self, t: float) -> tuple[np.ndarray, np.ndarray, bool]:
        s = min(max((t - self.t0) / self.dur, 0.0), 1.0)
        h = 10 * s**3 - 15 * s**4 + 6 * s**5
        dh = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.dur
        d = self.p1 - self.p0
        return self.p0 + h * d, dh * d, s >= 1.0


class KinematicStandIn:
    """A fast kinematic Crazyflie with the VirtualCrazyflie interface (board frame, SI units)."""

    def __init__(
        self,
        cfg: Config,
        *,
        seed: int = 0,
        controller: str = "pid",
        noise: str = "lighthouse",
        truth: object | None = None,
        board_offset_m: float = 0.0,
        start_xy: tuple[float, float] = (0.0, 0.0),
        vbat0_V: float = 4.1,
        drain_Vps: float = 0.002,
        bandwidth_hz: float = 3.0,
    ) -> None:
        self.cfg = cfg
        self._board_wh = (cfg.board.width_m, cfg.board.height_m)
        self._px_m = cfg.sim.ink_resolution_m
        self.t = 0.0
        self.pos = np.array([start_xy[0], start_xy[1], 0.0])
        self.vel = np.zeros(3)
        self.yaw = 0.0
        self.motors_on = False
        self.crashed = False
        self.status = "landed"
        self._rng = np.random.default_rng(seed)
        self._noise = 0.0007 if noise == "lighthouse" else 0.0
        self._w = 2 * math.pi * bandwidth_hz
        self.param_table = ParamTable(
            default_values(cfg.sim, 2 if controller == "mellinger" else 1)
        )
        self._reset_t = -1e9
        self._vbat0, self._drain, self._flown_s = vbat0_V, drain_Vps, 0.0
        # setpoint state
        self._prio = "hl"  # who owns the motors: "hl" or "ll"
        self._ll: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._ll_t = -1e9
        self._ll_valid_until: float | None = None
        self._seg: _Segment | None = None
        self.high_level = HighLevelCommander(Planner())  # hl_command's plans (trajectories...)
        self._sp_pos = self.pos.copy()
        self._sp_vel = np.zeros(3)
        self._ink: list[list[tuple[float, float]]] = []
        self._inking = False

    # ----- commander inputs (board frame) -----
    def setpoint_full_state(self, pos, vel, acc, quat_xyzw, rates_radps) -> None:  # noqa: ANN001
        """A low-level full-state setpoint: takes priority over the high-level commander."""
        self._ll = (np.asarray(pos, float), np.asarray(vel, float), np.asarray(acc, float))
        self._low_level()

    def setpoint_position(self, x: float, y: float, z: float, yaw_deg: float) -> None:
        """A low-level position setpoint."""
        self._ll = (np.array([x, y, z], float), np.zeros(3), np.zeros(3))
        self._low_level()

    def setpoint(self, sp: Setpoint) -> None:
        """Any decoded setpoint, kinematically: absolute axes go to its position, velocity axes
        move at its velocity (hover's body-frame one turned by the yaw), axes that are off hold
        where the drone is; thrust 0 with z off (an RPYT zero) is motors off. Attitudes and
        thrust are not flown."""
        if sp.is_null or (sp.modes[2] == OFF and sp.thrust <= 0):
            self.setpoint_stop()
            return
        vel = np.asarray(sp.vel, float).copy()
        if sp.velocity_body:
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            vel[0], vel[1] = c * sp.vel[0] - s * sp.vel[1], s * sp.vel[0] + c * sp.vel[1]
        pos, v = self.pos.copy(), np.zeros(3)
        for k in range(3):
            if sp.modes[k] == ABS:
                pos[k] = sp.pos[k]
            elif sp.modes[k] == VEL:
                v[k] = vel[k]
        self._ll = (pos, v, np.zeros(3))
        self._low_level()

    def _low_level(self) -> None:
        self._prio, self._ll_t, self._ll_valid_until = "ll", self.t, None
        self._seg = None  # a low-level setpoint disables the high-level planner
        self.high_level.planner.stop()
        self.motors_on = True

    def setpoint_stop(self) -> None:
        """Motors off now."""
        self._ll = None
        self._motors_off()

    def notify_setpoint_stop(self, remain_valid_ms: int = 0) -> None:
        """Hand priority back to the high-level commander after ``remain_valid_ms``."""
        if self._prio == "ll":
            self._ll_valid_until = self.t + remain_valid_ms / 1000.0

    def hl_takeoff(self, height_m: float, duration_s: float, yaw_rad: float | None = 0.0) -> int:
        """Vertical take-off to the absolute height ``height_m`` (the yaw stays 0)."""
        self._plan(np.array([self.pos[0], self.pos[1], height_m]), duration_s, "takeoff")
        return 0

    def hl_land(self, height_m: float, duration_s: float, yaw_rad: float | None = 0.0) -> int:
        """Vertical landing to the absolute height ``height_m``; motors stop at the end."""
        self._plan(np.array([self.pos[0], self.pos[1], height_m]), duration_s, "land")
        return 0

    def hl_go_to(
        self,
        x: float,
        y: float,
        z: float,
        yaw_rad: float,
        duration_s: float,
        relative: bool = False,
    ) -> int:
        """Go to a point (absolute, or relative to the current position)."""
        p = np.array([x, y, z], float)
        self._plan(self._start_point() + p if relative else p, duration_s, "goto")
        return 0

    def hl_start_trajectory(self, pieces: list[tuple[float, np.ndarray]]) -> int:
        """Not flown by the stand-in (NotImplementedError): uploads are the simulator's."""
        raise NotImplementedError("the kinematic stand-in runs no uploaded trajectories")

    def hl_stop(self) -> int:
        """Stop the high-level planner: motors off if it has priority."""
        self._seg = None
        self.high_level.planner.stop()
        if self._prio == "hl":
            self._motors_off()
        return 0

    def hl_command(self, fn) -> int:  # noqa: ANN001 - Callable[[HighLevelCommander, float], ...]
        """Run ``fn(high_level, t)`` now; a plan it starts (a trajectory, a spiral...) is flown
        by the firmware's planner instead of the stand-in's own segments."""
        planner = self.high_level.planner
        if planner.state == IDLE:
            planner.tell_state(self._start_point(), self.vel, self.yaw)
        fn(self.high_level, self.t)
        if planner.state != IDLE:
            self._seg = None
            if self._prio == "hl":
                self.motors_on = True
        return 0

    def _start_point(self) -> np.ndarray:
        return self._sp_pos.copy() if self._prio == "hl" and self.motors_on else self.pos.copy()

    def _plan(self, target: np.ndarray, dur: float, kind: str) -> None:
        self.high_level.planner.stop()
        self._seg = _Segment(self._start_point(), target, self.t, dur, kind)
        if self._prio == "hl":
            self.motors_on = True

    def _motors_off(self) -> None:
        if self.motors_on and self.pos[2] > 0.02:
            self.crashed, self.status = True, "crashed"
        self.motors_on = False
        self._prio = "hl"

    # ----- supervisor -----
    def arm(self, do_arm: bool) -> bool:
        """Accepted; nothing changes (the stand-in is always armed)."""
        return True

    def crash_recovery(self) -> bool:
        """Recovered unless crashed."""
        return not self.crashed

    def emergency_stop(self) -> None:
        """Motors off now (a drone in the air crashes)."""
        self.setpoint_stop()

    def emergency_stop_watchdog(self) -> None:
        """Nothing to refresh: the stand-in has no emergency-stop watchdog."""

    def supervisor_info(self) -> int:
        """Armed and able to fly; "flying" above the board, "high-level active" with a plan."""
        bits = _READY
        if self.status == "flying" and self.pos[2] > _AIRBORNE_M:
            bits |= IS_FLYING
        if self._seg is not None or self.high_level.planner.state != IDLE:
            bits |= HL_ACTIVE
        return bits

    def reboot(self) -> None:
        """The parameters back to their defaults and stored values; the motion goes on."""
        self.param_table.reboot()

    # ----- parameters -----
    def set_param(self, name: str, value: float) -> None:
        """Set a firmware parameter (KeyError, ValueError as the firmware's table);
        ``kalman.resetEstimation`` >= 1 restarts the variances' settling."""
        v = self.param_table.set(name, value)
        if name == "kalman.resetEstimation" and v >= 1:
            self._reset_t = self.t
        elif name == "hlCommander.groupmask":
            self.high_level.group_mask = int(v)

    def get_param(self, name: str) -> float:
        """Read a firmware parameter (KeyError for unknown names)."""
        return self.param_table.get(name)

    # ----- simulation -----
    def advance(self, dt_s: float) -> None:
        """Run the commander and the point-mass dynamics for ``dt_s`` seconds in 1 ms steps."""
        n = max(1, int(round(dt_s / 0.001)))
        h = dt_s / n
        for _ in range(n):
            self._step(h)

    def _setpoint(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        if self._prio == "ll":
            if self._ll_valid_until is not None and self.t >= self._ll_valid_until:
                self._prio = "hl"
                if self._seg is None and self.high_level.planner.state == IDLE:
                    self._motors_off()  # a high-level commander with no plan stops the motors
                    return None
            else:
                age = self.t - self._ll_t
                if age > _WATCHDOG_STOP_S:
                    self._motors_off()
                    return None
                if age > _WATCHDOG_LEVEL_S and self._ll is not None:
                    return self.pos.copy(), np.zeros(3), np.zeros(3)
                return self._ll
        if self._seg is None:
            ev = self.high_level.planner.evaluate(self.t)
            if ev is not None:
                return ev[0], ev[1], ev[2]
            if self.motors_on:
                self._motors_off()
            return None
        p, v, done = self._seg.eval(self.t)
        if done and self._seg.kind == "land":
            self._seg = None
            self._motors_off()
            return None
        return p, v, np.zeros(3)

    def _step(self, h: float) -> None:
        sp = self._setpoint() if self.motors_on else None
        if sp is not None:
            p, v, a = sp
            self._sp_pos, self._sp_vel = p.copy(), v.copy()
            acc = self._w**2 * (p - self.pos) + 2 * self._w * (v - self.vel) + a
            self._flown_s += h
        else:
            acc = np.array([0.0, 0.0, -9.81]) if self.pos[2] > 0 else -self.vel / h
        self.vel = self.vel + h * acc
        self.pos = self.pos + h * self.vel
        if self.pos[2] < 0.0:
            self.pos[2] = 0.0
            self.vel[2] = max(self.vel[2], 0.0)
            if not self.motors_on:
                self.vel[:] = 0.0
        if not self.crashed:
            self.status = "flying" if self.motors_on else "landed"
        self.t += h
        self._ink_step()

    def _ink_step(self) -> None:
        touching = self.pos[2] <= 0.0005
        if touching:
            pt = (float(self.pos[0]), float(self.pos[1]))
            if not self._inking:
                self._ink.append([pt])
            elif math.dist(pt, self._ink[-1][-1]) > 2e-4:
                self._ink[-1].append(pt)
        self._inking = touching

    # ----- telemetry -----
    def estimate(self) -> dict[str, float]:
        """The onboard estimate: stateEstimate.*, kalman.varX/Y/Z (position variances, m^2: the
        firmware's 100, 100, 1 at the instant of a reset, then settling from 0.02 with a 0.15 s
        time constant to 1e-5), kalman.varPX/PY/PZ (velocity variances, (m/s)^2: 1e-4 after a
        reset, settling to 3e-5), lighthouse.status (2), lighthouse.bsActive (3), pm.vbat."""
        n = self._rng.normal(0.0, self._noise, 3) if self._noise else np.zeros(3)
        p = self.pos + n
        since = self.t - self._reset_t
        if since <= 0.0:
            pvar = [100.0, 100.0, 1.0]
        else:
            pvar = [1e-5 + 0.02 * math.exp(-since / 0.15)] * 3
        vvar = 3e-5 + 7e-5 * math.exp(-max(since, 0.0) / 0.3)
        cz, sz = math.cos(self.yaw / 2), math.sin(self.yaw / 2)
        return {
            "stateEstimate.x": float(p[0]),
            "stateEstimate.y": float(p[1]),
            "stateEstimate.z": float(p[2]),
            "stateEstimate.vx": float(self.vel[0]),
            "stateEstimate.vy": float(self.vel[1]),
            "stateEstimate.vz": float(self.vel[2]),
            "stateEstimate.qx": 0.0,
            "stateEstimate.qy": 0.0,
            "stateEstimate.qz": sz,
            "stateEstimate.qw": cz,
            "kalman.varX": pvar[0],
            "kalman.varY": pvar[1],
            "kalman.varZ": pvar[2],
            "kalman.varPX": vvar,
            "kalman.varPY": vvar,
            "kalman.varPZ": vvar,
            "lighthouse.status": 2.0,
            "lighthouse.bsActive": 3.0,
            "pm.vbat": self._vbat0
            - self._drain * self._flown_s
            - (0.25 if self.motors_on else 0.0),
        }

    def motors(self) -> np.ndarray:
        """Motor commands in [0, 1]."""
        return np.full(4, 0.55 if self.motors_on else 0.0)

    def true_state(self) -> np.ndarray:
        """(13,) [r, q scalar first, v world, w body]."""
        return np.concatenate([self.pos, [math.cos(self.yaw / 2), 0, 0, math.sin(self.yaw / 2)],
                               self.vel, np.zeros(3)])  # fmt: skip

    def contact(self) -> dict[str, object]:
        """Stylus tip (board frame, m), normal force (N), inking (as VirtualCrazyflie.contact)."""
        touching = bool(self.pos[2] <= 0.0005)
        return {
            "tip": tuple(float(v) for v in self.pos),
            "normal_force_N": 0.05 if touching else 0.0,
            "inking": touching and self.motors_on,
        }

    def log_row(self, mode: str) -> list[float]:
        """One row for :data:`magnasketch.flightlog.FLIGHTLOG_HEADER`."""
        e = self.estimate()
        x = self.true_state()
        c = self.contact()
        tip, fn, ink = c["tip"], c["normal_force_N"], c["inking"]
        m = self.motors()
        row = [self.t, float(MODES.index(mode)), *self._sp_pos, *self._sp_vel,
               e["stateEstimate.x"], e["stateEstimate.y"], e["stateEstimate.z"],
               e["stateEstimate.vx"], e["stateEstimate.vy"], e["stateEstimate.vz"],
               *x[0:7], 0.0, 0.0, math.degrees(self.yaw), *m, e["pm.vbat"],
               fn, *tip, float(ink), math.nan, math.nan, math.nan]  # fmt: skip
        assert len(row) == len(FLIGHTLOG_HEADER)
        return row

    def ink_strokes(self) -> list[np.ndarray]:
        """The inked polylines (board frame, m)."""
        return [np.asarray(s) for s in self._ink if len(s) > 1]

    def render_png(self, path: str | Path) -> None:
        """Write the ink on the board as a PNG (black on white, board centred, y up)."""
        from PIL import Image, ImageDraw

        from magnasketch.fileio import atomic_path

        (width_m, height_m), px_m = self._board_wh, self._px_m
        wpx, hpx = int(round(width_m / px_m)), int(round(height_m / px_m))
        img = Image.new("L", (wpx, hpx), 255)
        d = ImageDraw.Draw(img)
        for s in self._ink:
            pts = [((x + width_m / 2) / px_m, (height_m / 2 - y) / px_m) for x, y in s]
            if len(pts) > 1:
                d.line(pts, fill=0, width=2)
            else:
                d.point(pts, fill=0)
        with atomic_path(path) as tmp:
            img.save(tmp, format="PNG")
