"""Telemetry of the virtual Crazyflie: what its log variables and the simulator's truth say.

A mixin of :class:`magnasketch.sim.vehicle.VirtualCrazyflie` (it reads the vehicle's state
attributes). Board frame, SI units; angles in degrees where the name says so.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from magnasketch.firmware.stabilizer import O_GAP, O_NORMAL, O_TIPX, O_TIPY, euler_legacy_deg
from magnasketch.flightlog import FLIGHTLOG_HEADER, MODES
from magnasketch.model import attitude

if TYPE_CHECKING:
    from magnasketch.config import Config
    from magnasketch.firmware.commander import Setpoint
    from magnasketch.sim.sensors import LighthouseEstimator
    from magnasketch.sim.world import World


class VehicleTelemetry:
    """Estimate, motors, truth, contact and log rows."""

    x: np.ndarray
    plant: np.ndarray
    pwm: np.ndarray
    cfg: Config
    sp: Setpoint
    estimator: LighthouseEstimator
    board_offset_m: float
    _motor_on_s: float
    _last_contact: np.ndarray
    world: World
    t: float  # simulation time (s), a property of the vehicle

    def _yaw_true(self) -> float:
        return attitude.yaw_wxyz(self.x[3:7])

    def tilt_deg(self) -> float:
        """Angle between body z and world z (deg)."""
        return float(attitude.tilt_deg(self.x[3:7]))

    def euler_deg(self) -> tuple[float, float, float]:
        """True roll, pitch, yaw (deg, ZYX, standard signs)."""
        roll, legacy_pitch, yaw = euler_legacy_deg(self.x[3:7])  # the firmware's numba copy: fast
        return float(roll), float(-legacy_pitch), float(yaw)

    @property
    def vbat(self) -> float:
        """Battery voltage (V): slow discharge while flying plus a drop with the load."""
        sim_cfg = self.cfg.sim
        load = float(self.pwm.mean()) / 65535.0
        return (sim_cfg.battery_full_V - sim_cfg.battery_sag_Vps * self._motor_on_s
                - sim_cfg.battery_load_V * load)  # fmt: skip

    def estimate(self) -> dict[str, float]:
        """The onboard estimate as logged by the firmware: ``stateEstimate.*`` (m, m/s,
        quaternion), ``kalman.varX/Y/Z`` (position variances, m^2), ``kalman.varPX/PY/PZ``
        (velocity variances, (m/s)^2), ``lighthouse.status`` (0 not receiving, 2 estimating),
        ``lighthouse.bsActive`` (bitmap of base stations in view) and ``pm.vbat`` (V)."""
        e = self.estimator
        w, x, y, z = self.x[3:7]
        pvar, vvar = e.position_variance, e.velocity_variance
        return {
            "stateEstimate.x": float(e.pos[0]),
            "stateEstimate.y": float(e.pos[1]),
            "stateEstimate.z": float(e.pos[2]),
            "stateEstimate.vx": float(e.vel[0]),
            "stateEstimate.vy": float(e.vel[1]),
            "stateEstimate.vz": float(e.vel[2]),
            "stateEstimate.qx": float(x),
            "stateEstimate.qy": float(y),
            "stateEstimate.qz": float(z),
            "stateEstimate.qw": float(w),
            "kalman.varX": float(pvar[0]),
            "kalman.varY": float(pvar[1]),
            "kalman.varZ": float(pvar[2]),
            "kalman.varPX": float(vvar[0]),
            "kalman.varPY": float(vvar[1]),
            "kalman.varPZ": float(vvar[2]),
            "lighthouse.status": float(e.lh_status),
            "lighthouse.bsActive": float(e.lh_active),
            "pm.vbat": self.vbat,
        }

    def motors(self) -> np.ndarray:
        """(4,) motor PWM ratios in [0, 1] (M1..M4)."""
        return self.pwm / 65535.0

    def true_state(self) -> np.ndarray:
        """(13,) true state [r, q (scalar first), v, w] in the board frame."""
        return self.x.copy()

    def _contact_now(self) -> np.ndarray:
        from magnasketch.model.dynamics import contact_info

        c = contact_info(self.x, self.plant)
        return np.array([c[0], c[1], c[4], c[3]])

    def contact(self) -> dict[str, object]:
        """Stylus tip (board frame, m; z on the board when touching), normal force (N), inking."""
        c = self._last_contact
        gap = float(c[O_GAP])
        tipz = self.board_offset_m + gap
        return {
            "tip": (float(c[O_TIPX]), float(c[O_TIPY]), tipz),
            "normal_force_N": float(c[O_NORMAL]),
            # only the board takes ink (the tip may stand on the floor or a pad, e.g. parked)
            "inking": gap < self.cfg.sim.ink_gap_m and self.world.what(c[O_TIPX], c[O_TIPY]) == "board",
        }

    def log_row(self, mode: str | int) -> list[float]:
        """One row of :data:`magnasketch.flightlog.FLIGHTLOG_HEADER` for the current instant."""
        mi = MODES.index(mode) if isinstance(mode, str) else int(mode)
        sp = self.sp
        nan = math.nan
        spv = [nan] * 6 if sp.is_null else [*sp.pos, *sp.vel]
        e = self.estimator
        r, pch, yw = self.euler_deg()
        c = self.contact()
        tip = c["tip"]
        row = [
            self.t, float(mi), *spv, *e.pos, *e.vel, *self.x[0:3], *self.x[3:7], r, pch, yw,
            *self.motors(), self.vbat, c["normal_force_N"], tip[0], tip[1], tip[2],  # type: ignore[index]
            1.0 if c["inking"] else 0.0,
            nan, nan, nan,  # ref_*: the vehicle does not know the intended position
        ]  # fmt: skip
        assert len(row) == len(FLIGHTLOG_HEADER)
        return [float(v) for v in row]
