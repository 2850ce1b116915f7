"""Condensed linear MPC over a horizon of N inputs, with everything that does not change cached.

Prediction (error-state coordinates): dx_{k+1} = A dx_k + B du_k + c_k, k = 0..N-1, dx_0 fixed.
Cost: sum_{k=1}^{N-1} (dx_k - r_k)' Q (dx_k - r_k) + (dx_N - r_N)' Qf (dx_N - r_N) + sum_k du_k' R du_k.
Bounds: du_min <= du_k <= du_max. Condensing gives min 0.5 U'HU + g'U with a constant H (built and
inverted once) and a linear term computed each step by an O(N n^2) backward recursion.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from magnasketch.model.errorstate import difference
from magnasketch.mpc.boxqp import solve_box_qp


@njit(cache=True)
def linear_term(A, B, Q, Qf, R, dx0, r, c, ur):  # type: ignore[no-untyped-def]
    """g = Gamma' Qbar (free response - reference) - Rbar ur; r, c (N, n): r[k] targets dx_{k+1};
    ur (N, m) is the reference input deviation (the input cost is (du - ur)' R (du - ur))."""
    N, n = r.shape
    m = B.shape[1]
    z = np.empty((N, n))
    prev = dx0
    for k in range(N):
        prev = A @ prev + c[k]
        z[k] = prev
    g = np.empty(N * m)
    lam = Qf @ (z[N - 1] - r[N - 1])
    g[(N - 1) * m : N * m] = B.T @ lam - R @ ur[N - 1]
    for k in range(N - 2, -1, -1):
        lam = Q @ (z[k] - r[k]) + A.T @ lam
        g[k * m : (k + 1) * m] = B.T @ lam - R @ ur[k]
    return g


@njit(cache=True)
def mpc_step(x, base, r, c, ur, A, B, Q, Qf, R, H, Hinv, lb, ub, warm, tol, max_iter):  # type: ignore[no-untyped-def]
    """One receding-horizon solve from state x (13,): windows r, c, ur of length N."""
    g = linear_term(A, B, Q, Qf, R, difference(x, base), r, c, ur)
    return solve_box_qp(H, Hinv, g, lb, ub, warm, tol, max_iter)


@dataclass
class CondensedMPC:
    """A cached MPC problem; :meth:`solve` returns the optimal input sequence."""

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    Qf: np.ndarray
    N: int
    du_min: np.ndarray
    du_max: np.ndarray
    tol: float = 1e-9
    max_iter: int = 500
    H: np.ndarray = field(init=False)
    Hinv: np.ndarray = field(init=False)
    lb: np.ndarray = field(init=False)
    ub: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n, m, N = self.A.shape[0], self.B.shape[1], self.N
        gamma = np.zeros((N * n, N * m))
        blk = [self.B]
        for _ in range(N - 1):
            blk.append(self.A @ blk[-1])
        for k in range(N):
            for j in range(k + 1):
                gamma[k * n : (k + 1) * n, j * m : (j + 1) * m] = blk[k - j]
        qbar = np.kron(np.eye(N), self.Q)
        qbar[-n:, -n:] = self.Qf
        H = gamma.T @ qbar @ gamma + np.kron(np.eye(N), self.R)
        self.H = (H + H.T) / 2
        L = np.linalg.cholesky(self.H)
        Linv = np.linalg.solve(L, np.eye(N * m))
        self.Hinv = Linv.T @ Linv
        self.lb = np.tile(self.du_min, N)
        self.ub = np.tile(self.du_max, N)
        self._gamma = gamma
        self._qbar = qbar

    def linear_term(
        self, dx0: np.ndarray, r: np.ndarray, c: np.ndarray, ur: np.ndarray | None = None
    ) -> np.ndarray:
        """The QP's linear term for initial error state dx0 (n,), targets r (N, n), offsets c (N, n)
        and reference input deviations ur (N, m, default 0)."""
        if ur is None:
            ur = np.zeros((self.N, self.B.shape[1]))
        return linear_term(self.A, self.B, self.Q, self.Qf, self.R, dx0, r, c, ur)

    def solve(
        self,
        dx0: np.ndarray,
        r: np.ndarray,
        c: np.ndarray,
        warm: np.ndarray | None = None,
        ur: np.ndarray | None = None,
    ) -> tuple[np.ndarray, int, int, float]:
        """(dU (N, m), status, iterations, KKT residual). ``warm`` is a guess of dU, e.g. the last
        solution shifted by one step."""
        g = self.linear_term(dx0, r, c, ur)
        u0 = -(self.Hinv @ g) if warm is None else warm.ravel()
        U, status, it, res = solve_box_qp(
            self.H, self.Hinv, g, self.lb, self.ub, u0, self.tol, self.max_iter
        )
        return U.reshape(self.N, -1), int(status), int(it), float(res)
