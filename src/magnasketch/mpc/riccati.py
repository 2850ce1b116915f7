"""The LTV window's QP solved by Riccati recursions, with and without motor bounds (numba).

The window's QP (see :mod:`magnasketch.mpc.ltv`), in error coordinates, stages j = 0..N-1:

    minimise 0.5 sum_j (x_{j+1}' W_j x_{j+1} + u_j' R u_j)
    subject to x_{j+1} = A_j x_j + B_j u_j + d_j,  x_0 = dx0,  lb_j <= u_j <= ub_j

with W_j = Q, W_{N-1} = Qf. Without active bounds one backward Riccati pass and one forward pass
give the exact solution (O(N n^3), written out as loops: no allocation or BLAS call per stage).
With bounds, a primal-dual active-set method (Hintermueller, Ito and Kunisch 2002) fixes the
inputs of its active set at their bounds and solves each equality-constrained subproblem with
the same Riccati pass; the multipliers come from one adjoint pass. It stops when the active set
repeats, which is an exact KKT point; the caller checks the KKT residual and falls back to the
condensed active-set solver if the method has not converged in ``PDAS_MAX_ITER`` iterations.
"""

from __future__ import annotations

import numpy as np
from numba import njit

PDAS_MAX_ITER = 25
"""Primal-dual active-set iterations before the condensed solver takes over."""


@njit(cache=True)
def _solve_small(S, G):  # type: ignore[no-untyped-def]
    """G <- S^-1 G in place (S (m, m) overwritten), Gaussian elimination with partial pivoting."""
    m, nc = S.shape[0], G.shape[1]
    for col in range(m):
        piv = col
        for r in range(col + 1, m):
            if abs(S[r, col]) > abs(S[piv, col]):
                piv = r
        if piv != col:
            for c in range(m):
                S[col, c], S[piv, c] = S[piv, c], S[col, c]
            for c in range(nc):
                G[col, c], G[piv, c] = G[piv, c], G[col, c]
        inv = 1.0 / S[col, col]
        for r in range(col + 1, m):
            f = S[r, col] * inv
            if f != 0.0:
                for c in range(col, m):
                    S[r, c] -= f * S[col, c]
                for c in range(nc):
                    G[r, c] -= f * G[col, c]
    for col in range(m - 1, -1, -1):
        inv = 1.0 / S[col, col]
        for c in range(nc):
            G[col, c] *= inv
        for r in range(col):
            f = S[r, col]
            if f != 0.0:
                for c in range(nc):
                    G[r, c] -= f * G[col, c]


@njit(cache=True)
def gains(A, B, d, Q, Qf, R, k0, N, fixed, bval, K, kff):  # type: ignore[no-untyped-def]
    """Fill K (N, m, n) and kff (N, m): u_j = -K_j x_j - kff_j is optimal for the window at k0
    with the inputs where ``fixed`` (N, m) held at ``bval`` (N, m)."""
    n, m = Q.shape[0], R.shape[0]
    P = Qf.copy()
    pv = np.zeros(n)  # work arrays, filled element by element (array expressions would allocate)
    PA = np.empty((n, n))
    PB = np.empty((n, m))
    Pd = np.empty(n)
    S = np.empty((m, m))
    G = np.empty((m, n + 1))
    BPd = np.empty(m)
    T = np.empty((n, n))
    Acl = np.empty((n, n))
    for j in range(N - 1, -1, -1):
        Ak, Bk, dk = A[k0 + j], B[k0 + j], d[k0 + j]
        for r in range(n):  # PA = P Ak, PB = P Bk, Pd = P dk + pv
            for c in range(n):
                PA[r, c] = 0.0
            for c in range(m):
                PB[r, c] = 0.0
            s = pv[r]
            for i in range(n):
                pri = P[r, i]
                for c in range(n):
                    PA[r, c] += pri * Ak[i, c]
                for c in range(m):
                    PB[r, c] += pri * Bk[i, c]
                s += pri * dk[i]
            Pd[r] = s
        for a in range(m):  # S = R + Bk' PB, G = Bk' [PA | Pd]
            for c in range(m):
                S[a, c] = R[a, c]
            for c in range(n + 1):
                G[a, c] = 0.0
        for i in range(n):
            for a in range(m):
                bia = Bk[i, a]
                for c in range(m):
                    S[a, c] += bia * PB[i, c]
                for c in range(n):
                    G[a, c] += bia * PA[i, c]
                G[a, n] += bia * Pd[i]
        anyfixed = False
        for a in range(m):
            BPd[a] = G[a, n]
            if fixed[j, a]:
                anyfixed = True
                for c in range(m):
                    S[a, c] = 0.0
                S[a, a] = 1.0
                for c in range(n):
                    G[a, c] = 0.0
                G[a, n] = -bval[j, a]
        _solve_small(S, G)
        for a in range(m):
            for c in range(n):
                K[j, a, c] = G[a, c]
            kff[j, a] = G[a, n]
        if j == 0:
            break
        for r in range(n):  # T = PA - PB K = P (Ak - Bk K)
            for c in range(n):
                v = PA[r, c]
                for a in range(m):
                    v -= PB[r, a] * G[a, c]
                T[r, c] = v
        if not anyfixed:
            # K optimal in every input: P <- Q + Ak' T, pv <- Ak' Pd - K' (Bk' Pd)
            for r in range(n):
                for c in range(n):
                    P[r, c] = Q[r, c]
            for i in range(n):
                for r in range(n):
                    air = Ak[i, r]
                    for c in range(n):
                        P[r, c] += air * T[i, c]
            for r in range(n):
                s = 0.0
                for i in range(n):
                    s += Ak[i, r] * Pd[i]
                for a in range(m):
                    s -= K[j, a, r] * BPd[a]
                pv[r] = s
        else:
            # any K (Joseph form): P <- Q + K'RK + Acl' T, pv <- Acl' (Pd - PB kff) + K'R kff
            for r in range(n):
                for c in range(n):
                    v = Ak[r, c]
                    for a in range(m):
                        v -= Bk[r, a] * G[a, c]
                    Acl[r, c] = v
            e = Pd - PB @ kff[j]
            Rk = R @ K[j]
            Rkff = R @ kff[j]
            for r in range(n):
                for c in range(n):
                    P[r, c] = Q[r, c]
            for i in range(n):
                for r in range(n):
                    air = Acl[i, r]
                    for c in range(n):
                        P[r, c] += air * T[i, c]
            for a in range(m):
                for r in range(n):
                    kar = K[j, a, r]
                    for c in range(n):
                        P[r, c] += kar * Rk[a, c]
            for r in range(n):
                s = 0.0
                for i in range(n):
                    s += Acl[i, r] * e[i]
                for a in range(m):
                    s += K[j, a, r] * Rkff[a]
                pv[r] = s
        for r in range(n):
            for c in range(r + 1, n):
                v = 0.5 * (P[r, c] + P[c, r])
                P[r, c] = v
                P[c, r] = v


@njit(cache=True)
def forward(A, B, d, k0, N, dx0, K, kff, du, X):  # type: ignore[no-untyped-def]
    """Fill du (N, m) and the predicted error states X (N + 1, n) of the feedback policy."""
    n, m = dx0.shape[0], kff.shape[1]
    for c in range(n):
        X[0, c] = dx0[c]
    for j in range(N):
        x = X[j]
        for a in range(m):
            s = -kff[j, a]
            for c in range(n):
                s -= K[j, a, c] * x[c]
            du[j, a] = s
        Ak, Bk = A[k0 + j], B[k0 + j]
        for r in range(n):
            s = d[k0 + j, r]
            for c in range(n):
                s += Ak[r, c] * x[c]
            for a in range(m):
                s += Bk[r, a] * du[j, a]
            X[j + 1, r] = s


@njit(cache=True)
def gradient(A, B, d, Q, Qf, R, k0, N, du, X, grad):  # type: ignore[no-untyped-def]
    """Fill grad (N, m): the cost's gradient in du at inputs du with states X (adjoint pass)."""
    n, m = Q.shape[0], R.shape[0]
    lam = np.zeros(n)
    nxt = np.empty(n)
    for j in range(N - 1, -1, -1):
        W = Qf if j == N - 1 else Q
        for r in range(n):  # lam_{j+1} = W_j x_{j+1} + A_{j+1}' lam_{j+2}
            s = 0.0
            for c in range(n):
                s += W[r, c] * X[j + 1, c]
            if j < N - 1:
                An = A[k0 + j + 1]
                for c in range(n):
                    s += An[c, r] * lam[c]
            nxt[r] = s
        for r in range(n):
            lam[r] = nxt[r]
        Bk = B[k0 + j]
        for a in range(m):
            s = 0.0
            for b in range(m):
                s += R[a, b] * du[j, b]
            for r in range(n):
                s += Bk[r, a] * lam[r]
            grad[j, a] = s


@njit(cache=True)
def kkt_residual(du, grad, fixed, bval, lb, ub, scale):  # type: ignore[no-untyped-def]
    """The box QP's KKT residual, relative to ``scale`` (as :func:`boxqp.solve_box_qp` checks it):
    in the box, zero gradient on free inputs, the right sign on those held at a bound."""
    N, m = du.shape
    res = 0.0
    for j in range(N):
        for a in range(m):
            i = j * m + a
            u, g = du[j, a], grad[j, a]
            if u > ub[i] + 1e-12 or u < lb[i] - 1e-12:
                r = max(u - ub[i], lb[i] - u) * scale
            elif fixed[j, a] and bval[j, a] == ub[i]:
                r = max(g, 0.0)
            elif fixed[j, a]:
                r = max(-g, 0.0)
            else:
                r = abs(g)
            res = max(res, r)
    return res / scale


@njit(cache=True)
def pdas(A, B, d, Q, Qf, R, k0, N, dx0, lb, ub, du, X, K, kff):  # type: ignore[no-untyped-def]
    """Primal-dual active set from the unconstrained solution ``du`` (N, m) (overwritten with the
    result; X, K, kff are work arrays). Returns (iterations, KKT residual, converged)."""
    m = R.shape[0]
    fixed = np.zeros((N, m), np.bool_)
    bval = np.zeros((N, m))
    grad = np.empty((N, m))
    zero = np.zeros((N, m))
    Xz = np.empty_like(X)
    # the residual's scale: the gradient at du = 0 (the condensed QP's linear term)
    for j in range(N):
        K[j] = 0.0
        kff[j] = 0.0
    forward(A, B, d, k0, N, dx0, K, kff, zero, Xz)
    gradient(A, B, d, Q, Qf, R, k0, N, zero, Xz, grad)
    scale = 1.0 + np.max(np.abs(grad))
    have_grad = False
    for it in range(1, PDAS_MAX_ITER + 1):
        changed = False
        for j in range(N):
            for a in range(m):
                i = j * m + a
                if fixed[j, a]:
                    at_ub = bval[j, a] == ub[i]
                    keep = grad[j, a] <= 0.0 if at_ub else grad[j, a] >= 0.0
                    if not keep:
                        fixed[j, a] = False
                        changed = True
                elif du[j, a] > ub[i]:
                    fixed[j, a], bval[j, a], changed = True, ub[i], True
                elif du[j, a] < lb[i]:
                    fixed[j, a], bval[j, a], changed = True, lb[i], True
        if not changed and have_grad:
            return it - 1, kkt_residual(du, grad, fixed, bval, lb, ub, scale), True
        gains(A, B, d, Q, Qf, R, k0, N, fixed, bval, K, kff)
        forward(A, B, d, k0, N, dx0, K, kff, du, X)
        gradient(A, B, d, Q, Qf, R, k0, N, du, X, grad)
        have_grad = True
    return PDAS_MAX_ITER, kkt_residual(du, grad, fixed, bval, lb, ub, scale), False
