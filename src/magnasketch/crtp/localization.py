"""The localization port (6) of the virtual Crazyflie (``crtp_localization_service.c``, 2026.08)
and the fusion of external positions into its state estimate, as a motion-capture setup uses it.

Channel 0, external position ``<fff`` (x, y, z, m, positioning frame; cflib
``cf.extpos.send_extpos``); channel 2, packed positions (items ``<Bhhh``: id, mm; the drone's own
id is the last byte of its radio address, 0xE7); channel 1, generic, by its first byte: 2 short LPP
packet (answered ``[2, dest, 0]``: no Loco deck), 3 emergency stop and 4 its watchdog (deprecated,
the supervisor's), 8 external pose ``<Bfffffff`` (x, y, z, qx, qy, qz, qw; cflib ``send_extpose``),
9 packed poses (items ``<BhhhI``: id, mm, compressed quaternion), 11 persist Lighthouse data
(answered ``[11, 1]``). Nothing else is answered; packets too short for what they carry (the
firmware would read stale bytes) are ignored.

Fusion (:class:`FusedEstimator`, wrapping the vehicle's Lighthouse estimator): each measurement
goes into a per-axis constant-velocity Kalman filter of the estimate's correction, with the
measurement SD ``locSrv.extPosStdDev`` (0.01 m by default; poses also pull the roll/pitch estimate
error with ``locSrv.extQuatStdDev``) and the firmware's process noise. With the base stations in
view the Lighthouse measurements (SD ``sim.lighthouse_jitter_m``) keep pulling the estimate too,
so a 1 cm external position moves it little; without them (``sim.lighthouse_visible = false``, a
mocap-only setup) the estimate follows the external positions. The position variances the drone
logs (``kalman.varX/Y/Z``) are the filter's while external positions arrive.
"""

from __future__ import annotations

import math
import struct
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from magnasketch.crtp.codec import PORT_LOCALIZATION, decompress_quat
from magnasketch.sim.sensors import (
    FW_STEP_S,
    MAX_COVARIANCE,
    MIN_COVARIANCE,
    NOISE_FREE_MEAS_SD,
    PROC_NOISE_ACC,
    jitter_sd,
)

if TYPE_CHECKING:
    from magnasketch.crtp.server import VirtualCrazyflieServer

RADIO_ADDRESS = 0xE7E7E7E7E7
MY_ID = RADIO_ADDRESS & 0xFF
EXT_POSITION, GENERIC, EXT_POSITION_PACKED = 0, 1, 2
LPS_SHORT_LPP, EMERGENCY_STOP, EMERGENCY_STOP_WATCHDOG = 2, 3, 4
EXT_POSE, EXT_POSE_PACKED, LH_PERSIST_DATA = 8, 9, 11
DEFAULT_POS_SD, DEFAULT_QUAT_SD = 0.01, 4.5e-3
"""``locSrv.extPosStdDev`` (m) and ``extQuatStdDev`` defaults."""
ACTIVE_S = 0.5
"""External positions count as arriving (their variances reported) this long after the last."""


class FusedEstimator:
    """The vehicle's estimator with external positions fused in (see the module doc). Board
    frame, m, m/s. Everything not defined here is the wrapped estimator's."""

    def __init__(self, inner: Any, vehicle: Any) -> None:
        self._inner = inner
        self._vehicle = vehicle
        self._lock = threading.Lock()
        self._pending: list[tuple[np.ndarray, np.ndarray | None]] = []
        self.dt = float(inner.dt)
        self.pos = np.array(inner.pos, float)
        self.vel = np.array(inner.vel, float)
        self.last_measured_t: float | None = None
        self.measurements = 0
        self._reset_state()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def _reset_state(self) -> None:
        self.d = np.zeros(3)  # correction of the position (fused - inner), m
        self.dv = np.zeros(3)  # and of the velocity, m/s
        self.pp: np.ndarray | None = None  # covariance of the correction, per axis
        self.pv = np.zeros(3)
        self.vv = np.zeros(3)

    def measure(self, pos_board: np.ndarray, quat_xyzw: np.ndarray | None = None) -> None:
        """An external position (and orientation), board frame: fused at the next step."""
        with self._lock:
            self._pending.append((np.asarray(pos_board, float), quat_xyzw))

    def reset(self) -> None:
        """``kalman.resetEstimation`` (and a reboot): the wrapped estimator and the correction."""
        with self._lock:
            self._pending.clear()
        self._reset_state()
        self.last_measured_t = None
        self._inner.reset()

    def _param(self, name: str, default: float) -> float:
        try:
            return float(self._vehicle.get_param(name))
        except (KeyError, AttributeError):
            return default

    def update(self, true_pos: np.ndarray, true_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One estimator step: the wrapped estimate, then the correction predicted, pulled back
        by the Lighthouse measurement (if one was fused) and updated with every external
        position since the last step."""
        p_in, v_in = self._inner.update(true_pos, true_vel)
        with self._lock:
            pending, self._pending = self._pending, []
        if self.pp is None and not pending:
            self.pos, self.vel = p_in, v_in
            return self.pos, self.vel
        if self.pp is None:
            self.pp = np.array(self._inner.position_variance, float)
            self.vv = np.array(self._inner.velocity_variance, float)
        self._predict()
        if self._inner.visible:  # the Lighthouse solution, a measurement of d = 0
            sd = jitter_sd(self._inner.cfg) if self._inner.on else NOISE_FREE_MEAS_SD
            self._fuse(-self.d, np.broadcast_to(np.asarray(sd, float) ** 2, (3,)))
        r_pos = self._param("locSrv.extPosStdDev", DEFAULT_POS_SD) ** 2
        for z, quat in pending:
            self._fuse(z - p_in - self.d, np.full(3, r_pos))
            if quat is not None:
                self._fuse_attitude(quat)
            self.measurements += 1
            self.last_measured_t = float(self._vehicle.t)
        self.pos, self.vel = p_in + self.d, v_in + self.dv
        return self.pos, self.vel

    def _predict(self) -> None:
        dt = self.dt
        q_acc = (PROC_NOISE_ACC * FW_STEP_S) ** 2 * (dt / FW_STEP_S)  # velocity noise over dt
        self.d = self.d + dt * self.dv
        assert self.pp is not None
        self.pp = self.pp + 2 * dt * self.pv + dt * dt * self.vv + q_acc * dt * dt / 3
        self.pv = self.pv + dt * self.vv + q_acc * dt / 2
        self.vv = self.vv + q_acc

    def _fuse(self, innovation: np.ndarray, r: np.ndarray) -> None:
        assert self.pp is not None
        s = self.pp + r
        kp, kv = self.pp / s, self.pv / s
        self.d = self.d + kp * innovation
        self.dv = self.dv + kv * innovation
        pp, pv, vv = self.pp, self.pv, self.vv
        self.pp = np.clip(pp - kp * pp, MIN_COVARIANCE, MAX_COVARIANCE)
        self.pv = pv - kp * pv
        self.vv = np.clip(vv - kv * pv, MIN_COVARIANCE, MAX_COVARIANCE)

    def _fuse_attitude(self, quat_xyzw: np.ndarray) -> None:
        """Pull the roll/pitch estimate error towards the pose's (both about the body x, y)."""
        inner = self._inner
        sd = getattr(inner, "_att_sd", 0.0)
        if sd <= 0:
            return
        w, x, y, z = self._vehicle.true_state()[3:7]
        qx, qy, qz, qw = (float(v) for v in quat_xyzw)
        # body-frame rotation from the true attitude to the measured one: conj(q_true) * q_meas
        ex = w * qx - x * qw - y * qz + z * qy
        ey = w * qy + x * qz - y * qw - z * qx
        measured = np.array([2 * ex, 2 * ey])
        r = self._param("locSrv.extQuatStdDev", DEFAULT_QUAT_SD) ** 2
        k = sd * sd / (sd * sd + r)
        inner.attitude_error = inner.attitude_error + k * (measured - inner.attitude_error)

    @property
    def position_variance(self) -> np.ndarray:
        """``kalman.varX/Y/Z`` (m^2): the filter's while external positions arrive."""
        if self.pp is not None and self.active:
            return self.pp.copy()
        return self._inner.position_variance

    @property
    def active(self) -> bool:
        """External positions arrived within the last :data:`ACTIVE_S`."""
        t = self.last_measured_t
        return t is not None and float(self._vehicle.t) - t <= ACTIVE_S


class LocalizationService:
    """Port 6: decode, answer as the firmware does, fuse external positions."""

    def __init__(self, srv: VirtualCrazyflieServer) -> None:
        self.srv = srv
        self.received = 0
        self.clear_logs()
        v = srv.vehicle
        est = getattr(v, "estimator", None)
        if est is not None and hasattr(est, "update") and not isinstance(est, FusedEstimator):
            v.estimator = FusedEstimator(est, v)
        self.estimator: FusedEstimator | None = getattr(v, "estimator", None)
        if not isinstance(self.estimator, FusedEstimator):
            self.estimator = None

    def handle(self, ch: int, data: bytes) -> None:
        """One packet on the localization port."""
        data = bytes(data)
        if ch == EXT_POSITION and len(data) >= 12:
            self._position(struct.unpack("<fff", data[:12]))
        elif ch == EXT_POSITION_PACKED:
            for i in range(len(data) // 7):
                pid, x, y, z = struct.unpack("<Bhhh", data[7 * i : 7 * i + 7])
                self.ext_pos[:] = (x / 1000.0, y / 1000.0, z / 1000.0)
                if pid == MY_ID:
                    self._position((x / 1000.0, y / 1000.0, z / 1000.0))
        elif ch == GENERIC and data:
            self._generic(data[0], data)

    def clear_logs(self) -> None:
        """What a boot leaves in the logged measurements: zeros."""
        self.ext_pos = np.zeros(3)  # ext_pos.X/Y/Z: the last position (own or a peer's)
        self.ext_pose = np.zeros(7)  # locSrv.x, y, z, qx, qy, qz, qw: the drone's own
        self.tick_ms = 0  # locSrvZ.tick: when the last own measurement came (ms, uint16)

    def log_values(self) -> dict[str, float]:
        """``ext_pos.*``, ``locSrv.*`` and ``locSrvZ.tick`` as the firmware logs them: the last
        measurements as received (positioning frame, m; zero before the first)."""
        out = {f"ext_pos.{a}": float(v) for a, v in zip("XYZ", self.ext_pos, strict=True)}
        names = ("x", "y", "z", "qx", "qy", "qz", "qw")
        out |= {f"locSrv.{n}": float(v) for n, v in zip(names, self.ext_pose, strict=True)}
        return out | {"locSrvZ.tick": float(self.tick_ms)}

    def _generic(self, kind: int, data: bytes) -> None:
        sup = self.srv.sup_port
        if kind == LPS_SHORT_LPP and len(data) >= 2:
            self.srv.send(PORT_LOCALIZATION, GENERIC, bytes([LPS_SHORT_LPP, data[1], 0]))
        elif kind == EMERGENCY_STOP:
            sup.emergency_stop()
        elif kind == EMERGENCY_STOP_WATCHDOG:
            sup.emergency_stop_watchdog()
        elif kind == EXT_POSE and len(data) >= 29:
            x, y, z, qx, qy, qz, qw = struct.unpack("<7f", data[1:29])
            self._position((x, y, z), np.array([qx, qy, qz, qw]))
        elif kind == EXT_POSE_PACKED:
            for i in range((len(data) - 1) // 11):
                pid, x, y, z, q = struct.unpack("<BhhhI", data[1 + 11 * i : 12 + 11 * i])
                if pid == MY_ID:
                    self._position((x / 1000.0, y / 1000.0, z / 1000.0), decompress_quat(q))
                else:  # a peer's position (peer localization, not modelled) shows in ext_pos
                    self.ext_pos[:] = (x / 1000.0, y / 1000.0, z / 1000.0)
        elif kind == LH_PERSIST_DATA and len(data) >= 5:
            self.srv.send(PORT_LOCALIZATION, GENERIC, bytes([LH_PERSIST_DATA, 1]))

    def _position(self, pos_world: tuple[float, ...], quat_xyzw: np.ndarray | None = None) -> None:
        """A measurement in the positioning frame: logged as received (``ext_pos``, ``locSrv``),
        then to the board frame, into the filter."""
        p = np.array(pos_world, float)
        if quat_xyzw is None:
            self.ext_pos[:] = p
            self.ext_pose[0:3] = p
        else:
            self.ext_pose[0:3], self.ext_pose[3:7] = p, quat_xyzw
        self.tick_ms = int(self.srv.sim_time() * 1000.0) & 0xFFFF
        if not np.all(np.isfinite(p)) or (quat_xyzw is not None
                                          and not np.all(np.isfinite(quat_xyzw))):  # fmt: skip
            return  # the firmware would fuse NaN and lose its estimate; refused here
        self.received += 1
        board = self.srv.board
        if self.estimator is None:
            return
        q_b = None
        if quat_xyzw is not None:
            n = float(np.linalg.norm(quat_xyzw))
            q_b = board.quat_to_board(quat_xyzw / n) if n > 0 and math.isfinite(n) else None
        self.estimator.measure(board.pos_to_board(p), q_b)
