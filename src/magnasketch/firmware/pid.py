"""The stock Crazyflie PID controller: position/velocity loops (100 Hz, here in Python) and the
attitude/rate loops (500 Hz, numba, called from :mod:`magnasketch.firmware.stabilizer`).

Behaviour mirrored from the firmware (``pid.c``, ``position_controller_pid.c``,
``attitude_pid_controller.c``, ``controller_pid.c``):

- A full-state setpoint's position is tracked in ``modeAbs``; the position PID output *overwrites*
  the velocity setpoint, so the setpoint's velocity, acceleration, attitude and rates are ignored
  (only the quaternion's yaw is used).
- The D term differentiates the measurement, through a 2nd-order low-pass where enabled
  (20 Hz on the position/velocity loops; their kd is 0 by default).
- Velocity PIDs output tilt angles in degrees (legacy convention: pitch positive = nose up, so
  ``pitch = -pid_vx``, ``roll = -pid_vy``), clamped to +/- 20 deg; the z velocity PID output is
  scaled by 1000 and added to ``thrustBase`` (PWM counts of 65535), floored at ``thrustMin``.
- Attitude PIDs work in degrees, rate PIDs in deg/s with outputs saturated to int16.
- Angles/rates here use the firmware's legacy frame: roll about body x, pitch = -(pitch about
  body y), yaw about z; the pitch gyro is negated accordingly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from magnasketch.config.sim import SimConfig

UINT16_MAX = 65535.0


class Lpf2p:
    """Second-order Butterworth low-pass (the firmware's ``lpf2p``), applied sample by sample."""

    def __init__(self, sample_hz: float, cutoff_hz: float) -> None:
        fr = sample_hz / cutoff_hz
        ohm = math.tan(math.pi / fr)
        c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
        self.b0 = ohm * ohm / c
        self.b1 = 2.0 * self.b0
        self.b2 = self.b0
        self.a1 = 2.0 * (ohm * ohm - 1.0) / c
        self.a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c
        self.d1 = 0.0
        self.d2 = 0.0

    def reset(self) -> None:
        """Forget the filter history."""
        self.d1 = self.d2 = 0.0

    def apply(self, x: float) -> float:
        """Filter one sample."""
        d0 = x - self.d1 * self.a1 - self.d2 * self.a2
        if not math.isfinite(d0):
            d0 = x
        y = d0 * self.b0 + self.d1 * self.b1 + self.d2 * self.b2
        self.d2 = self.d1
        self.d1 = d0
        return y


class Pid:
    """One firmware PID (``pid.c``): P on error, D on -d(measured)/dt (optionally filtered),
    I clamped to ``i_limit``, feed-forward ``kff * desired``, output clamped to ``output_limit``
    (0 = no limit)."""

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float = 0.0,
        dt: float = 0.01,
        i_limit: float = 5000.0,
        kff: float = 0.0,
        filter_hz: float = 0.0,
        sample_hz: float = 100.0,
    ) -> None:
        self.kp, self.ki, self.kd, self.kff = kp, ki, kd, kff
        self.dt = dt
        self.i_limit = i_limit
        self.output_limit = 0.0
        self.filt = Lpf2p(sample_hz, filter_hz) if filter_hz > 0 else None
        self.desired = 0.0
        self.integ = 0.0
        self.prev = 0.0
        self.error = 0.0

    def reset(self) -> None:
        """``pidReset``: error, previous measurement, integral and filter to zero."""
        self.integ = 0.0
        self.prev = 0.0
        self.error = 0.0
        if self.filt is not None:
            self.filt.reset()

    def update(self, desired: float, measured: float) -> float:
        """One step: the controller output for ``desired`` vs ``measured``."""
        self.desired = desired
        self.error = desired - measured
        out = self.kp * self.error
        deriv = -(measured - self.prev) / self.dt
        if self.filt is not None:
            deriv = self.filt.apply(deriv)
        out += self.kd * deriv
        self.integ += self.error * self.dt
        if self.i_limit != 0.0:
            self.integ = min(max(self.integ, -self.i_limit), self.i_limit)
        out += self.ki * self.integ + self.kff * desired
        if self.output_limit != 0.0:
            out = min(max(out, -self.output_limit), self.output_limit)
        self.prev = measured
        return out


class PositionController:
    """Position and velocity PIDs at ``rate_hz`` (100 Hz): setpoint -> (thrust PWM, roll, pitch deg).

    Frames: positions/velocities in the world (board) frame, m and m/s; x/y are rotated into the
    yaw-aligned body frame as the firmware does.
    """

    def __init__(self, cfg: SimConfig, rate_hz: float = 100.0) -> None:
        dt = 1.0 / rate_hz
        lim, fc = cfg.pid_integration_limit, cfg.pid_filter_cutoff_hz
        kw = {"dt": dt, "i_limit": lim, "filter_hz": fc, "sample_hz": rate_hz}
        self.px = Pid(cfg.pid_pos_xy[0], cfg.pid_pos_xy[1], **kw)
        self.py = Pid(cfg.pid_pos_xy[0], cfg.pid_pos_xy[1], **kw)
        self.pz = Pid(cfg.pid_pos_z[0], cfg.pid_pos_z[1], **kw)
        self.vx = Pid(cfg.pid_vel_xy[0], cfg.pid_vel_xy[1], **kw)
        self.vy = Pid(cfg.pid_vel_xy[0], cfg.pid_vel_xy[1], **kw)
        self.vz = Pid(cfg.pid_vel_z[0], cfg.pid_vel_z[1], **kw)
        vmax = cfg.vel_max_mps * 1.1
        self.px.output_limit = self.py.output_limit = vmax
        self.pz.output_limit = max(cfg.vel_max_mps, 0.5) * 1.1
        self.vx.output_limit = self.vy.output_limit = cfg.rp_limit_deg * 1.1
        self.vz.output_limit = UINT16_MAX / 2 / 1000.0
        self.rp_limit = cfg.rp_limit_deg
        self.thrust_base = cfg.thrust_base_pwm
        self.thrust_min = cfg.thrust_min_pwm
        self.all = (self.px, self.py, self.pz, self.vx, self.vy, self.vz)

    def reset(self) -> None:
        """Reset all six PIDs (the firmware does this on every setpoint-mode change)."""
        for pid in self.all:
            pid.reset()

    def update(
        self,
        pos_sp: tuple[float, float, float],
        abs_xyz: tuple[bool, bool, bool],
        vel_sp: tuple[float, float, float],
        pos: np.ndarray,
        vel: np.ndarray,
        yaw_rad: float,
        velocity_body: bool = False,
    ) -> tuple[float, float, float]:
        """(thrust PWM, roll deg, legacy pitch deg). Axes not in ``abs_xyz`` use ``vel_sp``
        (world frame m/s, rotated into the yaw-aligned body frame; with ``velocity_body`` its x/y
        are already body-frame, as a hover setpoint's)."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        if abs_xyz[0]:
            vsx = self.px.update(pos_sp[0] * c + pos_sp[1] * s, pos[0] * c + pos[1] * s)
        else:
            vsx = vel_sp[0] if velocity_body else vel_sp[0] * c + vel_sp[1] * s
        if abs_xyz[1]:
            vsy = self.py.update(-pos_sp[0] * s + pos_sp[1] * c, -pos[0] * s + pos[1] * c)
        else:
            vsy = vel_sp[1] if velocity_body else vel_sp[1] * c - vel_sp[0] * s
        vsz = self.pz.update(pos_sp[2], pos[2]) if abs_xyz[2] else vel_sp[2]
        bvx = vel[0] * c + vel[1] * s
        bvy = -vel[0] * s + vel[1] * c
        pitch = -self.vx.update(vsx, bvx)
        roll = -self.vy.update(vsy, bvy)
        roll = min(max(roll, -self.rp_limit), self.rp_limit)
        pitch = min(max(pitch, -self.rp_limit), self.rp_limit)
        thrust = self.vz.update(vsz, vel[2]) * 1000.0 + self.thrust_base
        thrust = min(max(thrust, self.thrust_min), UINT16_MAX)
        return thrust, roll, pitch


# --- attitude / rate loops (numba) -------------------------------------------------------------
# six PIDs (the firmware's pidRoll, pidPitch, pidYaw of the attitude loop, pidRollRate,
# pidPitchRate, pidYawRate of the rate loop), each with its own gains: PID index * N_PID_GAINS + k
PID_ROLL, PID_PITCH, PID_YAW, PID_ROLL_RATE, PID_PITCH_RATE, PID_YAW_RATE = range(6)
K_P, K_I, K_D, K_FF, K_ILIM = range(5)
N_PID_GAINS = 5
N_ATT_GAINS = 6 * N_PID_GAINS
ATT_PARAM = ("pid_attitude.roll", "pid_attitude.pitch", "pid_attitude.yaw",
             "pid_rate.roll", "pid_rate.pitch", "pid_rate.yaw")  # fmt: skip
"""The parameter prefix of each PID (``<prefix>_kp``, ``_ki``, ``_kd``, ``_kff``)."""
# state vector layout: integrals and previous measurements of the 6 attitude/rate PIDs
S_INTEG = 0  # 6 values: roll, pitch, yaw attitude; roll, pitch, yaw rate
S_PREV = 6  # 6 values
N_ATT_STATE = 12
RATE_ROLL, RATE_PITCH = 1, 2
"""Bits of ``rate_mode``: roll / pitch in velocity (rate) mode, the setpoint's rate replaces the
attitude PID's output (``controller_pid.c``)."""


def gain(pid: int, k: int) -> int:
    """Index of gain ``k`` (K_P, K_I, K_D, K_FF, K_ILIM) of PID ``pid`` in the gains vector."""
    return pid * N_PID_GAINS + k


def attitude_gains(cfg: SimConfig) -> np.ndarray:
    """The attitude/rate PID gains as the flat vector the numba loop reads (roll and pitch start
    from the config's one roll/pitch set; ``pid_attitude.*`` / ``pid_rate.*`` writes set each)."""
    g = np.zeros(N_ATT_GAINS)
    kp, ki, ilim = cfg.pid_att_rp
    for pid in (PID_ROLL, PID_PITCH):
        g[gain(pid, K_P)], g[gain(pid, K_I)], g[gain(pid, K_ILIM)] = kp, ki, ilim
    g[gain(PID_YAW, K_P)], g[gain(PID_YAW, K_I)], g[gain(PID_YAW, K_D)] = cfg.pid_att_yaw[:3]
    g[gain(PID_YAW, K_ILIM)] = cfg.pid_att_yaw[3]
    kp, ki, kd, ilim = cfg.pid_rate_rp
    for pid in (PID_ROLL_RATE, PID_PITCH_RATE):
        g[gain(pid, K_P)], g[gain(pid, K_I)], g[gain(pid, K_D)] = kp, ki, kd
        g[gain(pid, K_ILIM)] = ilim
    g[gain(PID_YAW_RATE, K_P)], g[gain(PID_YAW_RATE, K_I)] = cfg.pid_rate_yaw[:2]
    g[gain(PID_YAW_RATE, K_ILIM)] = cfg.pid_rate_yaw[2]
    return g


@njit(cache=True)
def _pid(g, s, i, desired, error, measured, dt):  # type: ignore[no-untyped-def]
    """PID ``i``: P on the error, D on -d(measured)/dt, I clamped, feed-forward on desired."""
    b = i * N_PID_GAINS
    deriv = -(measured - s[S_PREV + i]) / dt
    integ = s[S_INTEG + i] + error * dt
    ilim = g[b + K_ILIM]
    if ilim != 0.0:
        integ = min(max(integ, -ilim), ilim)
    s[S_INTEG + i] = integ
    s[S_PREV + i] = measured
    return g[b + K_P] * error + g[b + K_D] * deriv + g[b + K_I] * integ + g[b + K_FF] * desired


@njit(cache=True)
def _sat16(v):  # type: ignore[no-untyped-def]
    if v > 32767.0:
        return 32767.0
    if v < -32767.0:
        return -32767.0
    return float(int(v))


@njit(cache=True)
def attitude_rate_step(  # type: ignore[no-untyped-def]
    g, s, euler_deg, gyro_dps, roll_d, pitch_d, yaw_d, dt, rate_mode=0, roll_rate_d=0.0,
    pitch_rate_d=0.0,
):  # fmt: skip
    """One 500 Hz attitude + rate step. ``euler_deg`` (roll, legacy pitch, yaw) and ``gyro_dps``
    (body x, y, z in deg/s, standard signs). ``rate_mode`` (bits RATE_ROLL, RATE_PITCH): that
    axis's desired rate is the setpoint's (``roll_rate_d``, ``pitch_rate_d``, deg/s, legacy
    pitch) instead of the attitude PID's. Returns (roll, pitch, yaw) actuator commands as the
    firmware's ``control_t`` (int16 range, yaw already negated)."""
    e_r = roll_d - euler_deg[0]
    e_p = pitch_d - euler_deg[1]
    e_y = yaw_d - euler_deg[2]
    while e_y > 180.0:
        e_y -= 360.0
    while e_y < -180.0:
        e_y += 360.0
    rr = _pid(g, s, PID_ROLL, roll_d, e_r, euler_deg[0], dt)
    pr = _pid(g, s, PID_PITCH, pitch_d, e_p, euler_deg[1], dt)
    yr = _pid(g, s, PID_YAW, yaw_d, e_y, euler_deg[2], dt)
    if rate_mode & RATE_ROLL:
        rr = roll_rate_d
    if rate_mode & RATE_PITCH:
        pr = pitch_rate_d
    wr, wp, wy = gyro_dps[0], -gyro_dps[1], gyro_dps[2]
    cr = _sat16(_pid(g, s, PID_ROLL_RATE, rr, rr - wr, wr, dt))
    cp = _sat16(_pid(g, s, PID_PITCH_RATE, pr, pr - wp, wp, dt))
    cy = _sat16(_pid(g, s, PID_YAW_RATE, yr, yr - wy, wy, dt))
    return cr, cp, -cy
