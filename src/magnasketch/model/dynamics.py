"""Nonlinear Crazyflie + stylus dynamics, compiled with numba.

State x (13,): r (3, m, board frame: the combined CoM, z = 0 when a level drone's stylus tip just
touches the board), q (4, unit quaternion body->world, scalar first), v (3, m/s, world frame),
w (3, rad/s, body frame). Input u (4,): motor commands, thrust_i = kt * u_i (N) along body z,
motor i = firmware motor M_i (M1 front-right, M2 back-right, M3 back-left, M4 front-left), torques
tau_x = l kt (-u1 - u2 + u3 + u4), tau_y = l kt (-u1 + u2 + u3 - u4), tau_z = km (-u1 + u2 - u3 + u4).

Every function is written so the same code runs on complex inputs (comparisons use ``.real``): the
linearisation differentiates it by complex step, exactly to machine precision.

Stylus/board contact (``contact`` = 2, compliant): the tip rests at ``tip`` in the body frame on an arm
with vertical stiffness kv and radial stiffness kr (travel each way, a stiff end stop beyond). With
nominal gap g0 (tip height above the board at rest):
- g0 <= 0: the arm is compressed by -g0; the drone is pushed up by kv*(-g0) (+ end stop); the board
  carries N = kv*(-g0) + F0 (magnet pull F0 at zero gap).
- 0 < g0 < s_max = min(F0/kv, travel): the magnet holds the tip on the board, the arm stretched by g0
  pulls the drone down by kv*g0; N = F0 - kv*g0 >= 0.
- g0 >= s_max: lifted off; the tip hangs s_max below rest, the magnet pull F0*(d/(d+gap))^2 at the
  remaining gap reaches the drone through the arm.
In contact the tip slides with Coulomb friction mu*N opposite its velocity, smoothed as
v/sqrt(|v|^2 + v_s^2); the arm deflects radially by friction/kr (clamped to its travel), which moves
the ink. Force and torque reach the drone at the tip.

Rotor drag: each rotor adds -k_d * omega_i * v_perp at the CoM (v_perp: the body-frame velocity in
the rotor plane; omega_i = sqrt(thrust_i / k_eta)), ~8 mN per m/s at hover. The parameter vector
holds k_d / sqrt(k_eta). ``contact`` = 1 is the paper's model: a constant
downward force plus its friction term mu*m*g*sign(v)*max(|v|, 1e-6) on all axes; 0 is free flight.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from magnasketch.model.attitude import to_body, to_world
from magnasketch.model.params import (
    ARM,
    BOARD_Z,
    CONTACT,
    DRAG,
    GRAV,
    JXX,
    JYY,
    JZZ,
    KHARD,
    KM,
    KR,
    KT,
    KV,
    MAG_D,
    MAG_F0,
    MASS,
    MU,
    PAPER_FRIC,
    PAPER_FZ,
    TIPX,
    TIPY,
    TIPZ,
    TRAVEL_R,
    TRAVEL_V,
    VSMOOTH,
)


@njit(cache=True)
def rotate(q: np.ndarray, v0, v1, v2):  # type: ignore[no-untyped-def]
    """R(q) @ v for scalar-first q."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r0 = (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y - w * z) * v1 + 2 * (x * z + w * y) * v2
    r1 = 2 * (x * y + w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z - w * x) * v2
    r2 = 2 * (x * z - w * y) * v0 + 2 * (y * z + w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2
    return r0, r1, r2


@njit(cache=True)
def rotate_t(q: np.ndarray, v0, v1, v2):  # type: ignore[no-untyped-def]
    """R(q)' @ v (world to body)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r0 = (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y + w * z) * v1 + 2 * (x * z - w * y) * v2
    r1 = 2 * (x * y - w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z + w * x) * v2
    r2 = 2 * (x * z + w * y) * v0 + 2 * (y * z - w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2
    return r0, r1, r2


@njit(cache=True)
def contact_info(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """[tip_x, tip_y, tip_z, normal_force_N, gap_m, fx, fy, fz]: stylus tip (world, incl. arm
    deflection), board normal force (>= 0), tip height above the board (0 in contact) and the total
    contact force on the drone (world frame, N)."""
    out = np.zeros(8, dtype=x.dtype)
    q = x[3:7]
    tx, ty, tz = rotate(q, p[TIPX], p[TIPY], p[TIPZ])
    px, py, pz = x[0] + tx, x[1] + ty, x[2] + tz
    mode = int(p[CONTACT])
    if mode == 1:
        out[0], out[1], out[2] = px, py, pz
        out[4] = pz - p[BOARD_Z]
        out[7] = -p[PAPER_FZ]
        for i in range(3):
            vi = x[7 + i]
            mag = vi if vi.real > 1e-6 else (-vi if vi.real < -1e-6 else 1e-6 + 0 * vi)
            sgn = 1.0 if vi.real > 0 else (-1.0 if vi.real < 0 else 0.0)
            out[5 + i] = out[5 + i] - p[PAPER_FRIC] * sgn * mag
        return out
    if mode == 0:
        out[0], out[1], out[2] = px, py, pz
        out[4] = pz - p[BOARD_Z]
        return out
    kv, e, f0 = p[KV], p[TRAVEL_V], p[MAG_F0]
    g0 = pz - p[BOARD_Z]
    smax = f0 / kv if f0 / kv < e else e
    if g0.real >= smax:
        gap = g0 - smax
        d = p[MAG_D]
        pull = f0 * (d / (d + gap)) ** 2
        out[0], out[1], out[2] = px, py, pz - smax
        out[4] = gap
        out[7] = -pull
        return out
    if g0.real <= 0:
        c = -g0
        fz = kv * c
        if c.real > e:
            fz = fz + p[KHARD] * (c - e)
        normal = fz + f0
    else:
        fz = -kv * g0
        normal = f0 - kv * g0
    # tip velocity (world) = v + R (w x tip)
    wx, wy, wz = x[10], x[11], x[12]
    cx = wy * p[TIPZ] - wz * p[TIPY]
    cy = wz * p[TIPX] - wx * p[TIPZ]
    cz = wx * p[TIPY] - wy * p[TIPX]
    rx, ry, _ = rotate(q, cx, cy, cz)
    vtx, vty = x[7] + rx, x[8] + ry
    scale = p[MU] * normal / np.sqrt(vtx * vtx + vty * vty + p[VSMOOTH] ** 2)
    ffx, ffy = -scale * vtx, -scale * vty
    dx, dy = ffx / p[KR], ffy / p[KR]
    dn = np.sqrt(dx * dx + dy * dy + 1e-30)
    if dn.real > p[TRAVEL_R]:
        dx, dy = dx * p[TRAVEL_R] / dn, dy * p[TRAVEL_R] / dn
    out[0], out[1], out[2] = px + dx, py + dy, p[BOARD_Z]
    out[3] = normal
    out[5], out[6], out[7] = ffx, ffy, fz
    return out


@njit(cache=True)
def state_derivative(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """dx/dt (13,) for state x and motor commands u (held constant)."""
    xd = np.empty_like(x)
    q = x[3:7]
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    wx, wy, wz = x[10], x[11], x[12]
    kt, km, arm = p[KT], p[KM], p[ARM]
    m = p[MASS]
    c = contact_info(x, p)
    thrust = kt * (u[0] + u[1] + u[2] + u[3])
    fx, fy, fz = rotate(q, 0.0 * thrust, 0.0 * thrust, thrust)
    xd[0], xd[1], xd[2] = x[7], x[8], x[9]
    xd[3] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    xd[4] = 0.5 * (qw * wx + qy * wz - qz * wy)
    xd[5] = 0.5 * (qw * wy + qz * wx - qx * wz)
    xd[6] = 0.5 * (qw * wz + qx * wy - qy * wx)
    if p[DRAG] != 0.0:
        sw = 0.0 * thrust  # sum of sqrt(thrust_i): the total rotor speed times sqrt(k_eta)
        for i in range(4):
            if u[i].real > 0:
                sw = sw + np.sqrt(kt * u[i])
        bvx, bvy, _ = rotate_t(q, x[7], x[8], x[9])
        dx_, dy_, dz_ = rotate(q, -p[DRAG] * sw * bvx, -p[DRAG] * sw * bvy, 0.0 * sw)
        fx, fy, fz = fx + dx_, fy + dy_, fz + dz_
    xd[7] = (fx + c[5]) / m
    xd[8] = (fy + c[6]) / m
    xd[9] = (fz + c[7]) / m - p[GRAV]
    # contact torque about the CoM, body frame: tip x (R' F)
    bx, by, bz = rotate_t(q, c[5], c[6], c[7])
    tx, ty, tz = p[TIPX], p[TIPY], p[TIPZ]
    tau_x = arm * kt * (-u[0] - u[1] + u[2] + u[3]) + (ty * bz - tz * by)
    tau_y = arm * kt * (-u[0] + u[1] + u[2] - u[3]) + (tz * bx - tx * bz)
    tau_z = km * (-u[0] + u[1] - u[2] + u[3]) + (tx * by - ty * bx)
    jx, jy, jz = p[JXX], p[JYY], p[JZZ]
    xd[10] = (tau_x - (jz - jy) * wy * wz) / jx
    xd[11] = (tau_y - (jx - jz) * wz * wx) / jy
    xd[12] = (tau_z - (jy - jx) * wx * wy) / jz
    return xd


@njit(cache=True)
def rk4_step(x: np.ndarray, u: np.ndarray, p: np.ndarray, h: float) -> np.ndarray:
    """One RK4 step of ``h`` seconds with u held; the quaternion is renormalised."""
    k1 = state_derivative(x, u, p)
    k2 = state_derivative(x + 0.5 * h * k1, u, p)
    k3 = state_derivative(x + 0.5 * h * k2, u, p)
    k4 = state_derivative(x + h * k3, u, p)
    xn = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    n = np.sqrt(xn[3] ** 2 + xn[4] ** 2 + xn[5] ** 2 + xn[6] ** 2)
    xn[3:7] = xn[3:7] / n
    return xn


@njit(cache=True)
def rk4_steps(x: np.ndarray, u: np.ndarray, p: np.ndarray, h: float, n: int) -> np.ndarray:
    """``n`` RK4 steps of ``h`` seconds with u held (zero-order hold)."""
    for _ in range(n):
        x = rk4_step(x, u, p, h)
    return x


@njit(cache=True)
def rollout(x0: np.ndarray, U: np.ndarray, p: np.ndarray, h: float) -> np.ndarray:
    """States (N+1, 13) from x0 under the commands U (N, 4), one RK4 step of h each."""
    X = np.empty((U.shape[0] + 1, x0.shape[0]), dtype=x0.dtype)
    X[0] = x0
    for k in range(U.shape[0]):
        X[k + 1] = rk4_step(X[k], U[k], p, h)
    return X


def rotor_drag_equal(
    q: np.ndarray, v: np.ndarray, thrust_N: np.ndarray, p: np.ndarray
) -> np.ndarray:
    """The rotor drag of :func:`state_derivative` for many states at once (numpy, not numba):
    (N, 3), world frame, for attitudes q (N, 4), velocities v (N, 3, m/s) and total thrusts (N,),
    N, shared equally by the four rotors (the differences between rotors change it by their
    squares, negligible for a drawing)."""
    sw = 2.0 * np.sqrt(np.maximum(thrust_N, 0.0))  # sum of sqrt(thrust_i), equal rotors
    vb = to_body(q, v)
    vb[:, 2] = 0.0
    return -p[DRAG] * sw[:, None] * to_world(q, vb)


@njit(cache=True)
def step_each(X: np.ndarray, u: np.ndarray, p: np.ndarray, h: float) -> np.ndarray:
    """One RK4 step from each row of X (N, 13) with the same u: (N, 13)."""
    out = np.empty_like(X)
    for k in range(X.shape[0]):
        out[k] = rk4_step(X[k], u, p, h)
    return out


@njit(cache=True)
def contact_batch(X: np.ndarray, p: np.ndarray) -> np.ndarray:
    """contact_info for each row of X (N, 13): (N, 8)."""
    out = np.empty((X.shape[0], 8), dtype=X.dtype)
    for k in range(X.shape[0]):
        out[k] = contact_info(X[k], p)
    return out
