"""The timed reference: what the optimiser tracks, in the board frame, SI units.

CSV header ``t,x,y,z,vx,vy,vz,ax,ay,az,yaw,pen`` (pen 1 = stylus down). The paper's 12-column
waypoint format ``x,y,z,u,v,w,phi,theta,psi,p,q,r`` (one row per dt, Euler angles in rad, body
rates in rad/s) is read too; its attitude and rates are kept and used as the attitude reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.csvtable import (
    check_uniform_time,
    format_csv,
    read_numeric_csv,
    require_columns,
)
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text

REFERENCE_HEADER = ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw", "pen"]
PAPER_HEADER = ["x", "y", "z", "u", "v", "w", "phi", "theta", "psi", "p", "q", "r"]


@dataclass(frozen=True)
class Reference:
    """A reference sampled every ``dt`` s. Arrays have one row per sample.

    pos/vel/acc: (N, 3) m, m/s, m/s^2 in the board frame; yaw: (N,) rad; pen: (N,) 1 down, 0 up.
    euler/rates: optional (N, 3) roll-pitch-yaw (rad) and body rates (rad/s) from the paper format.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    yaw: np.ndarray
    pen: np.ndarray
    euler: np.ndarray | None = None
    rates: np.ndarray | None = None

    @property
    def dt(self) -> float:
        """Sample period (s)."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.01

    def __len__(self) -> int:
        return len(self.t)


def reference_from_paper_array(data: np.ndarray, dt: float = 0.01) -> Reference:
    """A Reference from the paper's 12 columns; acceleration by central difference of velocity."""
    n = len(data)
    t = np.arange(n) * dt
    vel = data[:, 3:6].copy()
    acc = np.gradient(vel, dt, axis=0) if n > 1 else np.zeros_like(vel)
    pen = (data[:, 2] <= 1e-3).astype(float)
    return Reference(
        t=t,
        pos=data[:, 0:3].copy(),
        vel=vel,
        acc=acc,
        yaw=data[:, 8].copy(),
        pen=pen,
        euler=data[:, 6:9].copy(),
        rates=data[:, 9:12].copy(),
    )


def read_reference(path: str | Path, dt: float = 0.01) -> Reference:
    """Read a reference CSV in our format or the paper's waypoint format (detected by header)."""
    names, data = read_numeric_csv(path, what="reference")
    what = f"reference {path}"
    if "t" in names:
        idx = require_columns(names, REFERENCE_HEADER, what)
        d = data[:, idx]
        check_uniform_time(d[:, 0], what)
        return Reference(
            t=d[:, 0], pos=d[:, 1:4], vel=d[:, 4:7], acc=d[:, 7:10], yaw=d[:, 10], pen=d[:, 11]
        )
    if any(c in names for c in PAPER_HEADER[3:]):
        idx = require_columns(names, PAPER_HEADER, what)
        if len(data) < 2:
            raise UserError(f"{what} needs at least two rows")
        return reference_from_paper_array(data[:, idx], dt)
    raise UserError(
        f"{what}: unrecognised columns {','.join(names)}; expected {','.join(REFERENCE_HEADER)} "
        f"or the paper's {','.join(PAPER_HEADER)}"
    )


def write_reference(ref: Reference, path: str | Path) -> None:
    """Write ``ref`` in our CSV format, atomically."""
    data = np.column_stack([ref.t, ref.pos, ref.vel, ref.acc, ref.yaw, ref.pen])
    atomic_write_text(path, format_csv(REFERENCE_HEADER, data))


def write_paper_waypoints(ref: Reference, path: str | Path) -> None:
    """Write ``ref`` in the paper's 12-column waypoint format (attitude level unless known)."""
    n = len(ref)
    euler = (
        ref.euler if ref.euler is not None else np.column_stack([np.zeros(n), np.zeros(n), ref.yaw])
    )
    rates = ref.rates if ref.rates is not None else np.zeros((n, 3))
    data = np.column_stack([ref.pos, ref.vel, euler, rates])
    atomic_write_text(path, format_csv(PAPER_HEADER, data))
