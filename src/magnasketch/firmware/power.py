"""Power distribution (``power_distribution_quadrotor.c``, legacy mixing) and the motor curve.

Legacy mixing of the controller's thrust/roll/pitch/yaw (PWM counts; pitch in the legacy sign,
positive = nose up; yaw already negated by the controller)::

    r = roll / 2, p = pitch / 2
    m1 = T - r + p + yaw   (front right)     m2 = T - r - p - yaw   (back right)
    m3 = T + r - p + yaw   (back left)       m4 = T + r + p - yaw   (front left)

then if the largest exceeds 65535 all four are lowered by the excess (keeping the differences), and
negatives become 0 (idle thrust 0). With the plant's torque map this gives: positive roll command ->
positive body-x torque, positive (legacy) pitch -> nose up (negative body-y torque), negative
``control.yaw`` -> positive body-z torque; the yaw chain agrees with the model's
``tau_z = km(-u1 + u2 - u3 + u4)``.

The motor curve turns each PWM ratio r = pwm / 65535 into the plant's command u (thrust = kt u):
``linear`` u = r; ``quadratic`` thrust = a r^2 + b r + c newtons (battery-compensated), u = thrust/kt.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from magnasketch.config.sim import SimConfig

# motor vector layout
M_QUAD, M_A, M_B, M_C, M_KT = 0, 1, 2, 3, 4
N_MOTOR = 5


def motor_params(cfg: SimConfig, kt_N: float) -> np.ndarray:
    """The motor-curve vector for :func:`pwm_to_u`."""
    m = np.zeros(N_MOTOR)
    m[M_QUAD] = 1.0 if cfg.motor_model == "quadratic" else 0.0
    m[M_A], m[M_B], m[M_C] = cfg.motor_thrust_poly_N
    m[M_KT] = kt_N
    return m


@njit(cache=True)
def distribute(thrust, roll, pitch, yaw, out):  # type: ignore[no-untyped-def]
    """Legacy mixing into ``out`` (4,) PWM counts in [0, 65535]."""
    r = float(int(roll / 2.0))
    p = float(int(pitch / 2.0))
    out[0] = thrust - r + p + yaw
    out[1] = thrust - r - p - yaw
    out[2] = thrust + r - p + yaw
    out[3] = thrust + r + p - yaw
    hi = max(max(out[0], out[1]), max(out[2], out[3]))
    red = hi - 65535.0 if hi > 65535.0 else 0.0
    for i in range(4):
        v = float(int(out[i] - red))
        out[i] = v if v > 0.0 else 0.0


@njit(cache=True)
def pwm_to_u(pwm, mp, out):  # type: ignore[no-untyped-def]
    """Plant commands ``out`` (4,) for PWM counts ``pwm`` (4,)."""
    for i in range(4):
        r = pwm[i] / 65535.0
        if mp[M_QUAD] > 0.5:
            out[i] = (mp[M_A] * r * r + mp[M_B] * r + mp[M_C]) / mp[M_KT] if r > 0 else 0.0
        else:
            out[i] = r


def hover_pwm(cfg: SimConfig, kt_N: float, weight_N: float) -> float:
    """PWM counts per motor at which four motors carry ``weight_N`` (for tests and docs)."""
    if cfg.motor_model != "quadratic":
        return weight_N / (4 * kt_N) * 65535.0
    a, b, c = cfg.motor_thrust_poly_N
    f = weight_N / 4 - c
    r = (-b + np.sqrt(b * b + 4 * a * f)) / (2 * a)
    return float(r * 65535.0)
