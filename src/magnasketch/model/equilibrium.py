"""Equilibria: free hover and resting on the board with a preload."""

from __future__ import annotations

import numpy as np

from magnasketch.config.model import ModelParams
from magnasketch.model.dynamics import contact_info
from magnasketch.model.params import GRAV, KT, MASS, pack


def hover(
    m: ModelParams, z: float = 0.5, xy: tuple[float, float] = (0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray]:
    """(x_eq (13,), u_eq (4,)): level, at rest, at height ``z`` (m, state frame); equal motor
    commands balancing gravity and the contact force there (the magnet pull in free air)."""
    p = pack(m)
    x = np.zeros(13)
    x[0], x[1], x[2] = xy[0], xy[1], z
    x[3] = 1.0
    fz = contact_info(x, p)[7]
    u = (p[MASS] * p[GRAV] - fz) / (4 * p[KT])
    return x, np.full(4, u)


def in_contact(m: ModelParams, preload_m: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
    """Level and at rest with the stylus pressed ``preload_m`` into the board (z = -preload)."""
    return hover(m, z=-preload_m)
