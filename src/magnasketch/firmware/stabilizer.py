"""The 1 kHz stabilizer loop with the plant inside it, compiled with numba.

Each tick: on even ticks (500 Hz) the attitude/rate PID or the Mellinger controller runs and power
distribution sets the four PWM values; the motors follow their commands with a first-order lag;
one RK4 step of the plant advances the state; a standing drone is held by the floor; the stylus
contact is recorded for the ink. The 100 Hz position loop and the commander run in Python between
calls (see :mod:`magnasketch.sim.vehicle`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from magnasketch.firmware.mellinger import mellinger_step
from magnasketch.firmware.pid import attitude_rate_step
from magnasketch.firmware.power import distribute, pwm_to_u
from magnasketch.model.dynamics import contact_info, rk4_step
from magnasketch.model.params import GRAV, KT, MASS

MODE_OFF, MODE_PID, MODE_MELLINGER = 0, 1, 2
# command vector layout (set by the Python side every 10 ms)
C_ROLL, C_PITCH, C_YAW, C_THRUST = 0, 1, 2, 3  # PID: desired legacy angles (deg), thrust PWM
C_SP = 4  # Mellinger: 17 values (controller_modes.N_MEL_SP: pos, vel, acc, yaw, rates, ...)
C_EST = 21  # Mellinger: 6 values (position, velocity estimate)
C_XYABS = 27  # Mellinger: its branch (controller_modes.MEL_*; 1: x/y position-controlled)
C_RATE_MODE, C_RATE_ROLL, C_RATE_PITCH = 28, 29, 30  # PID: rate-mode bits, rates (deg/s)
N_CMD = 31
# output per tick
O_TIPX, O_TIPY, O_GAP, O_NORMAL = 0, 1, 2, 3
N_OUT = 4
# world-frame floor: [z, crash speed]; status flags returned
F_CRASH_FLOOR = 1


@njit(cache=True)
def _yaw_wxyz(q):  # type: ignore[no-untyped-def]
    """Heading (rad) of a scalar-first quaternion: numba's copy of
    :func:`magnasketch.model.attitude.yaw_wxyz` (a Python function cannot be called from here)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@njit(cache=True)
def euler_legacy_deg(q):  # type: ignore[no-untyped-def]
    """(roll, legacy pitch = -pitch, yaw) in degrees from a scalar-first quaternion (ZYX)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    sp = 2 * (w * y - z * x)
    sp = 1.0 if sp > 1.0 else (-1.0 if sp < -1.0 else sp)
    pitch = math.asin(sp)
    yaw = _yaw_wxyz(q)
    return np.array([math.degrees(roll), -math.degrees(pitch), math.degrees(yaw)])


@njit(cache=True)
def _perturbed(q, err):  # type: ignore[no-untyped-def]
    """Scalar-first quaternion ``q`` times a rotation by ``err[0]`` rad about x then ``err[1]``
    rad about y (body frame): the attitude estimate of a true attitude ``q``."""
    cr, sr = math.cos(err[0] / 2), math.sin(err[0] / 2)
    cp, sp = math.cos(err[1] / 2), math.sin(err[1] / 2)
    e = np.array([cr * cp, sr * cp, cr * sp, sr * sp])  # Rx(err0) * Ry(err1)
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array([
        w * e[0] - x * e[1] - y * e[2] - z * e[3],
        w * e[1] + x * e[0] + y * e[3] - z * e[2],
        w * e[2] - x * e[3] + y * e[0] + z * e[1],
        w * e[3] + x * e[2] - y * e[1] + z * e[0],
    ])  # fmt: skip


@njit(cache=True)
def _record(x, p, out, i):  # type: ignore[no-untyped-def]
    c = contact_info(x, p)
    out[i, O_TIPX] = c[0]
    out[i, O_TIPY] = c[1]
    out[i, O_GAP] = c[4]
    out[i, O_NORMAL] = c[3]


@njit(cache=True)
def run_ticks(  # type: ignore[no-untyped-def]
    x, p, h, n, tick0, mode, cmd, att_gains, att_state, mel_gains, mel_state, motor_curve, motor_tau, pwm, u,
    gyro_noise, att_err, floor_z, crash_speed, out,
):  # fmt: skip
    """Advance ``n`` ticks of ``h`` seconds from global tick ``tick0``. Mutates ``att_state``,
    ``mel_state``, ``pwm`` (4, PWM counts), ``u`` (4, actual motor commands) and fills ``out``
    (n, N_OUT). ``gyro_noise`` (n, 3) rad/s; ``att_err`` (2,) the attitude estimate's error,
    rad, a rotation about the body x then y axis: the controllers see the true attitude times
    it. Returns (x, flags)."""
    ut = np.empty(4)
    pwm_to_u(pwm, motor_curve, ut)
    alpha = 1.0 if motor_tau <= 0 else 1.0 - math.exp(-h / motor_tau)
    dt_att = 2 * h
    flags = 0
    for i in range(n):
        if (tick0 + i) % 2 == 0:
            gyro = x[10:13] + gyro_noise[i]
            q_est = _perturbed(x[3:7], att_err)
            if mode == MODE_OFF:
                for j in range(4):
                    pwm[j] = 0.0
                att_state[:] = 0.0
            else:
                if mode == MODE_PID:
                    thrust = cmd[C_THRUST]
                    eul = euler_legacy_deg(q_est)
                    cr, cp, cy = attitude_rate_step(
                        att_gains, att_state, eul, gyro * (180.0 / math.pi),
                        cmd[C_ROLL], cmd[C_PITCH], cmd[C_YAW], dt_att, int(cmd[C_RATE_MODE]),
                        cmd[C_RATE_ROLL], cmd[C_RATE_PITCH],
                    )  # fmt: skip
                    if thrust <= 0:  # controllerPid: zero thrust reinitialises the PIDs
                        att_state[:] = 0.0
                else:
                    thrust, cr, cp, cy = mellinger_step(
                        mel_gains, mel_state, q_est, gyro, cmd[C_SP : C_SP + 17],
                        cmd[C_EST : C_EST + 6], int(cmd[C_XYABS]), dt_att,
                    )  # fmt: skip
                    if thrust <= 0:  # controllerMellinger resets itself without thrust
                        mel_state[:6] = 0.0
                        mel_state[6] = math.nan
                        mel_state[7] = math.nan
                if thrust <= 0:
                    for j in range(4):
                        pwm[j] = 0.0
                else:
                    distribute(thrust, cr, cp, cy, pwm)
            pwm_to_u(pwm, motor_curve, ut)
        for j in range(4):
            u[j] += alpha * (ut[j] - u[j])
        x = rk4_step(x, u, p, h)
        if x[2] < floor_z:
            if -x[9] > crash_speed:
                flags |= F_CRASH_FLOOR
            x[2] = floor_z
            x[7] = 0.0
            x[8] = 0.0
            if x[9] < 0:
                x[9] = 0.0
            # resting on its legs (motors carry less than half the weight): level, keep the
            # heading; with more thrust it may tilt, so the attitude integrators do not wind up
            if p[KT] * (u[0] + u[1] + u[2] + u[3]) < 0.5 * p[MASS] * p[GRAV]:
                yaw = _yaw_wxyz(x[3:7])
                x[3] = math.cos(yaw / 2)
                x[4] = 0.0
                x[5] = 0.0
                x[6] = math.sin(yaw / 2)
                x[10] = 0.0
                x[11] = 0.0
                x[12] = 0.0
        _record(x, p, out, i)
    return x, flags
