"""MPC linearised along the reference instead of about hover (time-varying, LTV).

The stylus's friction turns with the direction of motion and its magnet and spring act only in
contact, so a single hover linearisation mispredicts the drone while it draws. Here each step's
prediction uses the exact Jacobians of the RK4 step at the reference state and input of that step
(complex-step, in numba), in error coordinates relative to the reference:

    dx_{k+1} = A_k dx_k + B_k du_k + d_k,   d_k = f(xr_k, ur_k) (-) xr_{k+1}

with the same cost as the hover MPC. Without active bounds the QP is solved exactly by a Riccati
recursion (O(N n^3)); when its solution leaves the motor bounds, the window's condensed QP is built
and solved by the exact active-set solver (:mod:`magnasketch.mpc.boxqp`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from magnasketch.model.dynamics import rk4_steps
from magnasketch.model.errorstate import compose, difference
from magnasketch.mpc.boxqp import OPTIMAL, solve_box_qp

_EPS = 1e-30


@njit(cache=True)
def reference_model(X, U, p, h, ns):  # type: ignore[no-untyped-def]
    """(A (T, 12, 12), B (T, 12, 4), d (T-1, 12)) along reference states X (T, 13), inputs U (T, 4);
    one model step is ``ns`` RK4 steps of h / ns."""
    T = X.shape[0]
    A = np.empty((T, 12, 12))
    B = np.empty((T, 12, 4))
    d = np.zeros((max(T - 1, 0), 12))
    for k in range(T):
        x1 = rk4_steps(X[k], U[k], p, h / ns, ns)
        if k + 1 < T:
            d[k] = difference(x1, X[k + 1])
        uc = U[k].astype(np.complex128)
        for j in range(12):
            dj = np.zeros(12, np.complex128)
            dj[j] = 1j * _EPS
            xn = rk4_steps(compose(X[k], dj), uc, p, h / ns, ns)
            A[k, :, j] = difference(xn, x1).imag / _EPS
        xc = X[k].astype(np.complex128)
        for j in range(4):
            du = uc.copy()
            du[j] += 1j * _EPS
            xn = rk4_steps(xc, du, p, h / ns, ns)
            B[k, :, j] = difference(xn, x1).imag / _EPS
    return A, B, d


@njit(cache=True)
def _riccati(A, B, d, Q, Qf, R, k0, N):  # type: ignore[no-untyped-def]
    """Feedback K (N, m, n) and feedforward kff (N, m) for the window starting at step k0."""
    n, m = Q.shape[0], R.shape[0]
    K = np.empty((N, m, n))
    kff = np.empty((N, m))
    P = Qf.copy()
    pv = np.zeros(n)
    for j in range(N - 1, -1, -1):
        Ak, Bk, dk = A[k0 + j], B[k0 + j], d[k0 + j]
        PB = P @ Bk
        S = R + Bk.T @ PB
        G = np.linalg.solve(
            S, np.concatenate((PB.T @ Ak, (PB.T @ dk + Bk.T @ pv).reshape(m, 1)), axis=1)
        )
        K[j] = G[:, :n]
        kff[j] = G[:, n]
        Acl = Ak - Bk @ K[j]
        pv = Acl.T @ (P @ dk + pv)
        P = Q + Ak.T @ P @ Acl
        P = 0.5 * (P + P.T)
    return K, kff


@njit(cache=True)
def _condensed(A, B, d, Q, Qf, R, k0, N, dx0):  # type: ignore[no-untyped-def]
    """H, g of the window's condensed QP in du (N*m)."""
    n, m = Q.shape[0], R.shape[0]
    G = np.zeros((N * n, N * m))
    z = np.empty((N, n))
    prev = dx0.copy()
    for k in range(N):
        prev = A[k0 + k] @ prev + d[k0 + k]
        z[k] = prev
        for j in range(k + 1):
            if j == k:
                blk = B[k0 + k]
            else:
                blk = A[k0 + k] @ np.ascontiguousarray(G[(k - 1) * n : k * n, j * m : (j + 1) * m])
            G[k * n : (k + 1) * n, j * m : (j + 1) * m] = blk
    H = np.zeros((N * m, N * m))
    g = np.zeros(N * m)
    for k in range(N):
        W = Qf if k == N - 1 else Q
        Gk = np.ascontiguousarray(G[k * n : (k + 1) * n])
        WG = W @ Gk
        H += Gk.T @ WG
        g += WG.T @ z[k]
    for k in range(N):
        H[k * m : (k + 1) * m, k * m : (k + 1) * m] += R
    return 0.5 * (H + H.T), g


@njit(cache=True)
def ltv_step(A, B, d, Q, Qf, R, k0, N, dx0, lb, ub, tol, max_iter):  # type: ignore[no-untyped-def]
    """Optimal du (N, m) of the window at k0 from error state dx0; (du, status, iterations, kkt)."""
    m = R.shape[0]
    K, kff = _riccati(A, B, d, Q, Qf, R, k0, N)
    du = np.empty((N, m))
    x = dx0.copy()
    inside = True
    for j in range(N):
        du[j] = -(K[j] @ x) - kff[j]
        for i in range(m):
            if du[j, i] < lb[j * m + i] - 1e-12 or du[j, i] > ub[j * m + i] + 1e-12:
                inside = False
        x = A[k0 + j] @ x + B[k0 + j] @ du[j] + d[k0 + j]
    if inside:
        return du, OPTIMAL, 0, 0.0
    H, g = _condensed(A, B, d, Q, Qf, R, k0, N, dx0)
    L = np.linalg.cholesky(H)
    Li = np.linalg.solve(L, np.eye(N * m))
    Hinv = Li.T @ Li
    U, status, it, res = solve_box_qp(
        H, Hinv, g, lb, ub, np.clip(du.ravel(), lb, ub), tol, max_iter
    )
    return U.reshape(N, m), status, it, res
