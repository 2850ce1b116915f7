"""The 12-state error state in numba (dtype-generic: runs on complex inputs for complex step).

Error state [dr (3), phi (3), dv (3), dw (3)], the attitude error as Rodrigues parameters of
q0^-1 * q: q = q0 * [1, phi] / sqrt(1 + phi'phi). The one implementation, for numba and Python
callers alike (:func:`difference_rows` for many states at once).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def compose(x0, d):  # type: ignore[no-untyped-def]
    """x0 (+) d for an error state d (12,) of any dtype."""
    x = np.empty(13, dtype=d.dtype)
    for i in range(3):
        x[i] = x0[i] + d[i]
        x[7 + i] = x0[7 + i] + d[6 + i]
        x[10 + i] = x0[10 + i] + d[9 + i]
    s = np.sqrt(1.0 + d[3] * d[3] + d[4] * d[4] + d[5] * d[5])
    bw, bx, by, bz = 1.0 / s, d[3] / s, d[4] / s, d[5] / s
    aw, ax, ay, az = x0[3], x0[4], x0[5], x0[6]
    x[3] = aw * bw - ax * bx - ay * by - az * bz
    x[4] = aw * bx + ax * bw + ay * bz - az * by
    x[5] = aw * by - ax * bz + ay * bw + az * bx
    x[6] = aw * bz + ax * by - ay * bx + az * bw
    return x


@njit(cache=True)
def difference(x, x0):  # type: ignore[no-untyped-def]
    """x (-) x0 as an error state (12,), dtype of x."""
    e = np.empty(12, dtype=x.dtype)
    for i in range(3):
        e[i] = x[i] - x0[i]
        e[6 + i] = x[7 + i] - x0[7 + i]
        e[9 + i] = x[10 + i] - x0[10 + i]
    aw, ax, ay, az = x0[3], -x0[4], -x0[5], -x0[6]
    bw, bx, by, bz = x[3], x[4], x[5], x[6]
    qw = aw * bw - ax * bx - ay * by - az * bz
    e[3] = (aw * bx + ax * bw + ay * bz - az * by) / qw
    e[4] = (aw * by - ax * bz + ay * bw + az * bx) / qw
    e[5] = (aw * bz + ax * by - ay * bx + az * bw) / qw
    return e


@njit(cache=True)
def difference_rows(X, x0):  # type: ignore[no-untyped-def]
    """:func:`difference` of each row of X (N, 13) from x0: (N, 12), dtype of X."""
    out = np.empty((X.shape[0], 12), dtype=X.dtype)
    for k in range(X.shape[0]):
        out[k] = difference(X[k], x0)
    return out
