"""The optimised full-state trajectory: state, model accelerations and motor commands per step.

CSV header ``t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,u1,u2,u3,u4``: SI units, board frame,
quaternion scalar first (body to world), velocity in the world frame, body rates in the body frame,
acceleration from the model (world frame, gravity included, i.e. d v / dt), motor commands u in the
model's normalised units (thrust = kt * u). A setpoints file adds ``cmd_x,cmd_y,cmd_z``: the position
setpoints to send, compensated for the onboard controller (see :mod:`magnasketch.compensation`),
while ``x,y,z`` stay the intended positions.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.csvtable import check_uniform_time, format_csv, read_numeric_csv, require_columns
from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text

TRAJECTORY_HEADER = [
    "t", "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz",
    "ax", "ay", "az", "u1", "u2", "u3", "u4",
]  # fmt: skip
COMMAND_COLUMNS = ["cmd_x", "cmd_y", "cmd_z"]


def _state_columns(lo: int, hi: int, doc: str) -> property:
    """A read-only property: the columns ``lo:hi`` of the state ``x`` (a view, not a copy)."""

    def get(traj: Trajectory) -> np.ndarray:
        return traj.x[:, lo:hi]

    return property(get, doc=doc)


@dataclass(frozen=True)
class Trajectory:
    """t: (N,) s; x: (N, 13) states [r, q, v, w]; acc: (N, 3) m/s^2; u: (N, 4) motor commands."""

    t: np.ndarray
    x: np.ndarray
    acc: np.ndarray
    u: np.ndarray
    command: np.ndarray | None = None

    pos = _state_columns(0, 3, "(N, 3) position (m).")
    quat = _state_columns(3, 7, "(N, 4) quaternion, scalar first.")
    vel = _state_columns(7, 10, "(N, 3) world-frame velocity (m/s).")
    rates = _state_columns(10, 13, "(N, 3) body rates (rad/s).")

    @property
    def command_pos(self) -> np.ndarray:
        """(N, 3) position setpoints to send: the compensated ``command`` if any, else ``pos``."""
        return self.pos if self.command is None else self.command

    @property
    def dt(self) -> float:
        """Step (s)."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.01

    def __len__(self) -> int:
        return len(self.t)


def write_trajectory(traj: Trajectory, path: str | Path) -> None:
    """Write ``traj`` as CSV, atomically."""
    cols = [traj.t, traj.x, traj.acc, traj.u]
    header = list(TRAJECTORY_HEADER)
    if traj.command is not None:
        cols.append(traj.command)
        header += COMMAND_COLUMNS
    atomic_write_text(path, format_csv(header, np.column_stack(cols)))


def read_trajectory(path: str | Path) -> Trajectory:
    """Read our trajectory CSV, or the paper's header-less 17-column MPC output (dt 0.01 s)."""
    if not Path(path).is_file():
        raise UserError(f"trajectory {path} not found: check the path")
    with open(path, encoding="utf-8", errors="replace") as f:
        first = f.readline()
    if "t" not in [c.strip() for c in first.split(",")] and _looks_numeric(first):
        return read_paper_mpc_output(path)
    names, data = read_numeric_csv(path, what="trajectory")
    idx = require_columns(names, TRAJECTORY_HEADER, f"trajectory {path}")
    d = data[:, idx]
    check_uniform_time(d[:, 0], f"trajectory {path}")
    cmd = None
    if all(c in names for c in COMMAND_COLUMNS):
        cmd = data[:, [names.index(c) for c in COMMAND_COLUMNS]]
    return Trajectory(t=d[:, 0], x=d[:, 1:14], acc=d[:, 14:17], u=d[:, 17:21], command=cmd)


def _looks_numeric(line: str) -> bool:
    try:
        [float(c) for c in line.split(",")]
    except ValueError:
        return False
    return True


def read_paper_mpc_output(path: str | Path, dt: float = 0.01) -> Trajectory:
    """The paper's MPC output: no header, ``x..wz`` then 4 controls (deviations from its hover).

    Accelerations are the central difference of velocity; controls are kept as written.
    """
    _, data = read_numeric_csv(path, what="paper MPC output", header=False)
    if data.shape[1] != 17:
        raise UserError(f"paper MPC output {path}: {data.shape[1]} columns, expected 17")
    t = np.arange(len(data)) * dt
    vel = data[:, 7:10]
    acc = np.gradient(vel, dt, axis=0) if len(data) > 1 else np.zeros_like(vel)
    return Trajectory(t=t, x=data[:, 0:13].copy(), acc=acc, u=data[:, 13:17].copy())
