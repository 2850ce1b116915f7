"""MPC linearised along the reference instead of about hover (time-varying, LTV).

The stylus's friction turns with the direction of motion and its magnet and spring act only in
contact, so a single hover linearisation mispredicts the drone while it draws. Here each step's
prediction uses the exact Jacobians of the RK4 step at the reference state and input of that step
(complex-step, in numba), in error coordinates relative to the reference:

    dx_{k+1} = A_k dx_k + B_k du_k + d_k,   d_k = f(xr_k, ur_k) (-) xr_{k+1}

with the same cost as the hover MPC. Without active bounds the QP is solved exactly by a Riccati
recursion (O(N n^3), :mod:`magnasketch.mpc.riccati`); when its solution leaves the motor bounds, a
primal-dual active-set method solves the bounded QP with the same recursion, and only if that has
not converged is the window's condensed QP built and solved by the exact active-set solver
(:mod:`magnasketch.mpc.boxqp`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from magnasketch.model.dynamics import rk4_steps
from magnasketch.model.errorstate import compose, difference
from magnasketch.mpc.boxqp import OPTIMAL, solve_box_qp
from magnasketch.mpc.riccati import forward, gains, pdas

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
    """Optimal du (N, m) of the window at k0 from error state dx0; (du, status, iterations, kkt).

    The unconstrained optimum by Riccati; if it leaves the bounds, the primal-dual active set on
    Riccati passes (:mod:`magnasketch.mpc.riccati`); if that does not converge to a KKT point
    within ``tol``, the condensed QP and the exact primal active set (:mod:`magnasketch.mpc.boxqp`).
    """
    n, m = Q.shape[0], R.shape[0]
    K = np.empty((N, m, n))
    kff = np.empty((N, m))
    du = np.empty((N, m))
    X = np.empty((N + 1, n))
    gains(A, B, d, Q, Qf, R, k0, N, np.zeros((N, m), np.bool_), np.zeros((N, m)), K, kff)
    forward(A, B, d, k0, N, dx0, K, kff, du, X)
    inside = True
    for j in range(N):
        for i in range(m):
            if du[j, i] < lb[j * m + i] - 1e-12 or du[j, i] > ub[j * m + i] + 1e-12:
                inside = False
    if inside:
        return du, OPTIMAL, 0, 0.0
    start = np.minimum(np.maximum(du.ravel(), lb), ub)
    it, res, converged = pdas(A, B, d, Q, Qf, R, k0, N, dx0, lb, ub, du, X, K, kff)
    if converged and res <= tol:
        return du, OPTIMAL, it, res
    H, g = _condensed(A, B, d, Q, Qf, R, k0, N, dx0)
    L = np.linalg.cholesky(H)
    Li = np.linalg.solve(L, np.eye(N * m))
    Hinv = Li.T @ Li
    U, status, it2, res = solve_box_qp(H, Hinv, g, lb, ub, start, tol, max_iter)
    return U.reshape(N, m), status, it + it2, res
