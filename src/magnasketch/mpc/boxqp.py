"""Exact solver for box-constrained convex QPs with a fixed Hessian:

    minimise 0.5 U'HU + g'U  subject to  lb <= U <= ub.

Primal active-set method. Each equality-constrained subproblem on a working set W is solved through
the cached inverse Hessian: U = -Hinv (g + E lam) with (Hinv[W, W]) lam = -(b_W + (Hinv g)_W), so an
iteration costs O(n |W| + |W|^3) and no factorisation is repeated. Finite termination; the result is
checked against the KKT conditions and the status says whether it passed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

OPTIMAL, MAX_ITER, KKT_FAILED = 0, 1, 2
STATUS_NAMES = {OPTIMAL: "optimal", MAX_ITER: "iteration limit", KKT_FAILED: "KKT check failed"}


@njit(cache=True)
def _eqp(Hinv, w, W, nw, b):  # type: ignore[no-untyped-def]
    """Solution and multipliers with U[W[:nw]] fixed to b[:nw]."""
    n = w.shape[0]
    U = -w.copy()
    lam = np.zeros(nw)
    if nw == 0:
        return U, lam
    S = np.empty((nw, nw))
    rhs = np.empty(nw)
    for a in range(nw):
        ia = W[a]
        rhs[a] = -(b[a] - U[ia])  # -(b + w_W) with U = -w
        for c in range(nw):
            S[a, c] = Hinv[ia, W[c]]
    lam = np.linalg.solve(S, rhs)
    for a in range(nw):
        col = W[a]
        la = lam[a]
        for i in range(n):
            U[i] -= Hinv[i, col] * la
    return U, lam


@njit(cache=True)
def solve_box_qp(H, Hinv, g, lb, ub, U0, tol, max_iter):  # type: ignore[no-untyped-def]
    """Return (U, status, iterations, kkt_residual). U0 is a starting guess (clipped into the box)."""
    n = g.shape[0]
    w = Hinv @ g
    U = np.minimum(np.maximum(U0, lb), ub)
    W = np.empty(n, np.int64)
    side = np.empty(n, np.int64)  # +1 upper bound, -1 lower bound
    b = np.empty(n)
    inw = np.zeros(n, np.bool_)
    nw = 0
    for i in range(n):
        if U[i] >= ub[i]:
            W[nw], side[nw], b[nw] = i, 1, ub[i]
            inw[i] = True
            nw += 1
        elif U[i] <= lb[i]:
            W[nw], side[nw], b[nw] = i, -1, lb[i]
            inw[i] = True
            nw += 1
    scale = 1.0 + np.max(np.abs(g))
    it = 0
    status = MAX_ITER
    while it < max_iter:
        it += 1
        Ueq, lam = _eqp(Hinv, w, W, nw, b)
        step = 0.0
        for i in range(n):
            d = abs(Ueq[i] - U[i])
            if d > step:
                step = d
        if step <= 1e-14 * (1.0 + np.max(np.abs(U))):
            worst, ja = 0.0, -1
            for a in range(nw):
                v = side[a] * lam[a]  # must be >= 0
                if v < worst:
                    worst, ja = v, a
            if ja < 0 or -worst <= 1e-12 * scale:
                status = OPTIMAL
                U = Ueq
                for a in range(nw):
                    U[W[a]] = b[a]
                break
            inw[W[ja]] = False
            for a in range(ja, nw - 1):
                W[a], side[a], b[a] = W[a + 1], side[a + 1], b[a + 1]
            nw -= 1
            continue
        alpha, block, bside = 1.0, -1, 0
        for i in range(n):
            if inw[i]:
                continue
            p = Ueq[i] - U[i]
            if p > 0:
                a = (ub[i] - U[i]) / p
                if a < alpha:
                    alpha, block, bside = a, i, 1
            elif p < 0:
                a = (lb[i] - U[i]) / p
                if a < alpha:
                    alpha, block, bside = a, i, -1
        for i in range(n):
            U[i] += alpha * (Ueq[i] - U[i])
        if block >= 0:
            U[block] = ub[block] if bside > 0 else lb[block]
            W[nw], side[nw], b[nw] = block, bside, U[block]
            inw[block] = True
            nw += 1
    # KKT check: gradient zero on free variables, of the right sign on active ones, U in the box
    grad = H @ U + g
    bound = np.zeros(n, np.int64)
    for a in range(nw):
        bound[W[a]] = side[a]
    res = 0.0
    for i in range(n):
        if U[i] > ub[i] + 1e-12 or U[i] < lb[i] - 1e-12:
            r = max(U[i] - ub[i], lb[i] - U[i]) * scale
        elif bound[i] > 0:
            r = max(grad[i], 0.0)
        elif bound[i] < 0:
            r = max(-grad[i], 0.0)
        else:
            r = abs(grad[i])
        if r > res:
            res = r
    res /= scale
    if status == OPTIMAL and res > tol:
        status = KKT_FAILED
    return U, status, it, res
