"""Linearisation of the discretised (RK4, zero-order hold) dynamics as a 12-state error-state model.

Jacobians are computed by complex-step differentiation of the exact nonlinear step, so they are exact
to machine precision (tests compare them with central finite differences).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from magnasketch.model.dynamics import rk4_step
from magnasketch.model.errorstate import compose, difference

_EPS = 1e-30


@dataclass(frozen=True)
class LinearModel:
    """dx_{k+1} = A dx_k + B du_k about (x_eq, u_eq); dx in error-state coordinates."""

    A: np.ndarray
    B: np.ndarray
    x_eq: np.ndarray
    u_eq: np.ndarray
    dt: float


def discrete_jacobians(
    p: np.ndarray, x0: np.ndarray, u0: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """(A (12, 12), B (12, 4)) of the RK4 step at (x0, u0), error coordinates at x0 and at its image."""
    x1 = rk4_step(x0, u0, p, h)
    A = np.empty((12, 12))
    B = np.empty((12, 4))
    uc = u0.astype(complex)
    for j in range(12):
        d = np.zeros(12, complex)
        d[j] = 1j * _EPS
        xn = rk4_step(compose(x0.astype(complex), d), uc, p, h)
        A[:, j] = difference(xn, x1).imag / _EPS
    xc = x0.astype(complex)
    for j in range(4):
        du = uc.copy()
        du[j] += 1j * _EPS
        xn = rk4_step(xc, du, p, h)
        B[:, j] = difference(xn, x1).imag / _EPS
    return A, B


def linearize(p: np.ndarray, x_eq: np.ndarray, u_eq: np.ndarray, h: float) -> LinearModel:
    """The linear model about an equilibrium (x_eq, u_eq)."""
    A, B = discrete_jacobians(p, x_eq, u_eq, h)
    return LinearModel(A=A, B=B, x_eq=x_eq.copy(), u_eq=u_eq.copy(), dt=h)


def equilibrium_residual(p: np.ndarray, x_eq: np.ndarray, u_eq: np.ndarray, h: float) -> float:
    """|f_d(x_eq, u_eq) - x_eq| (max norm): ~0 at a true equilibrium."""
    return float(np.max(np.abs(rk4_step(x_eq, u_eq, p, h) - x_eq)))


def dlqr(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-horizon discrete LQR: (K, P) with u = -K x."""
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, (P + P.T) / 2
