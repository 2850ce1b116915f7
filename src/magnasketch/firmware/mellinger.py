"""The Mellinger controller (``controller_mellinger.c``), whole controller at 500 Hz, numba.

Unlike the PID it uses the setpoint's velocity, acceleration (feed-forward ``mass * acc``) and
body rates. Position PID with integral on the position error -> desired thrust vector; its
direction and the setpoint yaw give the desired rotation; the attitude error
``eR = vee(Rd' R - R' Rd)`` and the rate error give the moment in PWM-scaled units; the thrust is
``massThrust * (F_des . z_body)`` PWM. Computed here in standard body axes and converted to the
firmware's legacy outputs (``pitch = -M_y``, ``yaw = -M_z``) for :func:`power.distribute`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from magnasketch.config.sim import SimConfig

GRAVITY = 9.81
# gains vector layout
(KP_XY, KD_XY, KI_XY, IR_XY, KP_Z, KD_Z, KI_Z, IR_Z) = range(8)
(KR_XY, KW_XY, KIM_XY, IRM_XY, KDW_RP, KR_Z, KW_Z, KIM_Z, IRM_Z, MASS, MASS_THRUST) = range(8, 19)
N_MEL_GAINS = 19
# state vector layout: position integrals, moment integrals, previous rate errors (NaN = unset)
S_IX, S_IY, S_IZ, S_IMX, S_IMY, S_IMZ, S_PREV_EX, S_PREV_EY = range(8)
N_MEL_STATE = 8


def mellinger_gains(
    cfg: SimConfig, model_mass_kg: float, hover_pwm_per_N: float = 0.0
) -> np.ndarray:
    """The gains vector. Config mass 0 means the model's total mass; config massThrust 0 means
    ``hover_pwm_per_N`` (hover PWM per motor / weight: the motor curve's own scale at hover)."""
    g = np.zeros(N_MEL_GAINS)
    g[KP_XY : IR_XY + 1] = cfg.mel_pos_xy
    g[KP_Z : IR_Z + 1] = cfg.mel_pos_z
    g[KR_XY : KDW_RP + 1] = cfg.mel_att_xy
    g[KR_Z : IRM_Z + 1] = cfg.mel_att_z
    g[MASS] = cfg.mel_mass_kg if cfg.mel_mass_kg > 0 else model_mass_kg
    g[MASS_THRUST] = cfg.mel_mass_thrust if cfg.mel_mass_thrust > 0 else hover_pwm_per_N
    return g


def mellinger_reset(s: np.ndarray) -> None:
    """Integrals to zero, rate-error history unset."""
    s[:] = 0.0
    s[S_PREV_EX] = math.nan
    s[S_PREV_EY] = math.nan


@njit(cache=True)
def _clamp(v, lo, hi):  # type: ignore[no-untyped-def]
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True)
def mellinger_step(g, s, q, gyro, sp, est, branch, dt):  # type: ignore[no-untyped-def]
    """One step. ``q`` (4,) scalar-first attitude; ``gyro`` (3,) rad/s body; ``sp`` (17,): pos,
    vel, acc (world), yaw (rad), body rates (rad/s), roll (deg), legacy pitch (deg), thrust
    (PWM), z off (1.0); ``est`` (6,): position, velocity estimate; ``branch`` 1: x/y position
    control, 2: "manual mode, no assist" (the setpoint's attitude), 0: hover on z (the firmware's
    unknown combination; see :mod:`magnasketch.firmware.controller_modes`). Returns (thrust PWM,
    roll, pitch, yaw) as firmware ``control_t`` values; with z off the thrust is the
    setpoint's."""
    ex = sp[0] - est[0]
    ey = sp[1] - est[1]
    ez = sp[2] - est[2]
    evx = sp[3] - est[3]
    evy = sp[4] - est[4]
    evz = sp[5] - est[5]
    s[S_IZ] = _clamp(s[S_IZ] + ez * dt, -g[IR_Z], g[IR_Z])
    s[S_IX] = _clamp(s[S_IX] + ex * dt, -g[IR_XY], g[IR_XY])
    s[S_IY] = _clamp(s[S_IY] + ey * dt, -g[IR_XY], g[IR_XY])
    m = g[MASS]
    w, x, y, z = q[0], q[1], q[2], q[3]
    # rotation matrix columns
    r00 = 1 - 2 * (y * y + z * z)
    r01 = 2 * (x * y - w * z)
    r02 = 2 * (x * z + w * y)
    r10 = 2 * (x * y + w * z)
    r11 = 1 - 2 * (x * x + z * z)
    r12 = 2 * (y * z - w * x)
    r20 = 2 * (x * z - w * y)
    r21 = 2 * (y * z + w * x)
    r22 = 1 - 2 * (x * x + y * y)
    if branch == 1:
        tx = m * sp[6] + g[KP_XY] * ex + g[KD_XY] * evx + g[KI_XY] * s[S_IX]
        ty = m * sp[7] + g[KP_XY] * ey + g[KD_XY] * evy + g[KI_XY] * s[S_IY]
        yaw = sp[9]
    else:  # level out, hold z
        tx = 0.0
        ty = 0.0
        yaw = math.atan2(r10, r00)
    if branch == 1:
        tz = m * (sp[8] + GRAVITY) + g[KP_Z] * ez + g[KD_Z] * evz + g[KI_Z] * s[S_IZ]
    else:
        tz = m * GRAVITY + g[KP_Z] * ez + g[KD_Z] * evz + g[KI_Z] * s[S_IZ]
    thrust_n = tx * r02 + ty * r12 + tz * r22
    if branch == 2:  # the desired rotation: roll, pitch (standard sign), yaw; ZYX
        cr, sr = math.cos(math.radians(sp[13]) / 2), math.sin(math.radians(sp[13]) / 2)
        cp, sp_ = math.cos(-math.radians(sp[14]) / 2), math.sin(-math.radians(sp[14]) / 2)
        cy, sy = math.cos(sp[9] / 2), math.sin(sp[9] / 2)
        qw = cr * cp * cy + sr * sp_ * sy
        qx = sr * cp * cy - cr * sp_ * sy
        qy = cr * sp_ * cy + sr * cp * sy
        qz = cr * cp * sy - sr * sp_ * cy
        xd0 = 1 - 2 * (qy * qy + qz * qz)
        xd1 = 2 * (qx * qy + qw * qz)
        xd2 = 2 * (qx * qz - qw * qy)
        yd0 = 2 * (qx * qy - qw * qz)
        yd1 = 1 - 2 * (qx * qx + qz * qz)
        yd2 = 2 * (qy * qz + qw * qx)
        zd0 = 2 * (qx * qz + qw * qy)
        zd1 = 2 * (qy * qz - qw * qx)
        zd2 = 1 - 2 * (qx * qx + qy * qy)
    else:
        nrm = math.sqrt(tx * tx + ty * ty + tz * tz) + 1e-12
        zd0, zd1, zd2 = tx / nrm, ty / nrm, tz / nrm
        xc0, xc1 = math.cos(yaw), math.sin(yaw)
        # yd = normalize(zd x xc), xd = yd x zd
        yd0 = -zd2 * xc1
        yd1 = zd2 * xc0
        yd2 = zd0 * xc1 - zd1 * xc0
        n = math.sqrt(yd0 * yd0 + yd1 * yd1 + yd2 * yd2) + 1e-12
        yd0, yd1, yd2 = yd0 / n, yd1 / n, yd2 / n
        xd0 = yd1 * zd2 - yd2 * zd1
        xd1 = yd2 * zd0 - yd0 * zd2
        xd2 = yd0 * zd1 - yd1 * zd0
    rd = np.empty((3, 3))
    rd[0, 0], rd[1, 0], rd[2, 0] = xd0, xd1, xd2
    rd[0, 1], rd[1, 1], rd[2, 1] = yd0, yd1, yd2
    rd[0, 2], rd[1, 2], rd[2, 2] = zd0, zd1, zd2
    r = np.empty((3, 3))
    r[0, 0], r[0, 1], r[0, 2] = r00, r01, r02
    r[1, 0], r[1, 1], r[1, 2] = r10, r11, r12
    r[2, 0], r[2, 1], r[2, 2] = r20, r21, r22
    e = rd.T @ r - r.T @ rd
    erx, ery, erz = e[2, 1], e[0, 2], e[1, 0]
    ewx = sp[10] - gyro[0]
    ewy = sp[11] - gyro[1]
    ewz = sp[12] - gyro[2]
    dex = 0.0
    dey = 0.0
    if s[S_PREV_EX] == s[S_PREV_EX]:
        dex = (ewx - s[S_PREV_EX]) / dt
        dey = (ewy - s[S_PREV_EY]) / dt
    s[S_PREV_EX] = ewx
    s[S_PREV_EY] = ewy
    s[S_IMX] = _clamp(s[S_IMX] - erx * dt, -g[IRM_XY], g[IRM_XY])
    s[S_IMY] = _clamp(s[S_IMY] - ery * dt, -g[IRM_XY], g[IRM_XY])
    s[S_IMZ] = _clamp(s[S_IMZ] - erz * dt, -g[IRM_Z], g[IRM_Z])
    mx = -g[KR_XY] * erx + g[KW_XY] * ewx + g[KIM_XY] * s[S_IMX] + g[KDW_RP] * dex
    my = -g[KR_XY] * ery + g[KW_XY] * ewy + g[KIM_XY] * s[S_IMY] + g[KDW_RP] * dey
    mz = -g[KR_Z] * erz + g[KW_Z] * ewz + g[KIM_Z] * s[S_IMZ]
    thrust = sp[15] if sp[16] > 0.5 else g[MASS_THRUST] * thrust_n
    if thrust <= 0:
        return 0.0, 0.0, 0.0, 0.0
    return (
        min(thrust, 65535.0),
        _clamp(mx, -32000.0, 32000.0),
        _clamp(-my, -32000.0, 32000.0),
        _clamp(-mz, -32000.0, 32000.0),
    )
