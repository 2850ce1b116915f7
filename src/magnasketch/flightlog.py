"""The flight log written by every backend (simulator, virtual Crazyflie over UDP, real drone).

One row per controller tick (100 Hz), board frame, SI units, flushed as it is written so an aborted
flight keeps what it logged. Columns a backend cannot know (the true state on a real drone) are
empty (read back as NaN).

- ``t``: s since the start of the flight; ``mode``: flight phase name (see MODES)
- ``sp_*``: commanded position/velocity setpoint; ``est_*``: the onboard state estimate
- ``true_*``: simulator ground truth (position, quaternion scalar first); ``roll/pitch/yaw_deg``
- ``m1..m4``: motor commands in [0, 1]; ``vbat``: battery voltage (V)
- ``normal_force_N``: board normal force on the stylus; ``tip_*``: stylus tip; ``ink``: 1 if inking
- ``ref_*``: the trajectory's intended position when the setpoint sent (``sp_*``) was compensated;
  empty otherwise, and then ``sp_*`` is the reference. Metrics compare the estimate with ``ref_*``
  where given, else with ``sp_*``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from magnasketch.csvtable import require_columns
from magnasketch.errors import UserError

FLIGHTLOG_HEADER = [
    "t", "mode",
    "sp_x", "sp_y", "sp_z", "sp_vx", "sp_vy", "sp_vz",
    "est_x", "est_y", "est_z", "est_vx", "est_vy", "est_vz",
    "true_x", "true_y", "true_z", "true_qw", "true_qx", "true_qy", "true_qz",
    "roll_deg", "pitch_deg", "yaw_deg",
    "m1", "m2", "m3", "m4", "vbat",
    "normal_force_N", "tip_x", "tip_y", "tip_z", "ink",
    "ref_x", "ref_y", "ref_z",
]  # fmt: skip
REF_COLUMNS = 3
"""The last columns: the intended position at that instant when the setpoint sent differs from it
(setpoints compensated for the onboard controller's lag); empty when they are the same."""

MODES = ["idle", "takeoff", "goto", "descend", "hold", "draw", "lift", "land", "landed", "abort"]
"""Flight phases; the log stores the index into this list in the ``mode`` column."""


class FlightLogWriter:
    """Append rows to a log CSV, flushing each one to disk (``os.fsync`` every ``sync_every``)."""

    def __init__(self, path: str | Path, sync_every: int = 50) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f: IO[str] = open(self.path, "w", encoding="utf-8", buffering=1)  # noqa: SIM115
        self._f.write(",".join(FLIGHTLOG_HEADER) + "\n")
        self._n = 0
        self._sync_every = sync_every

    def write(self, row: Sequence[float]) -> None:
        """Write one row of ``len(FLIGHTLOG_HEADER)`` values (or without the trailing ``ref_*``);
        NaN is written as an empty field."""
        if len(row) == len(FLIGHTLOG_HEADER) - REF_COLUMNS:
            row = [*row, math.nan, math.nan, math.nan]
        if len(row) != len(FLIGHTLOG_HEADER):
            raise ValueError(f"log row has {len(row)} values, expected {len(FLIGHTLOG_HEADER)}")
        self._f.write(
            ",".join(
                "" if (v is None or (isinstance(v, float) and math.isnan(v))) else f"{v:.7g}"
                for v in row
            )
            + "\n"
        )
        self._n += 1
        if self._n % self._sync_every == 0:
            self.flush()

    def flush(self) -> None:
        """Push what is written to the disk."""
        import os

        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        """Flush and close (safe to call twice)."""
        if not self._f.closed:
            self.flush()
            self._f.close()

    def __enter__(self) -> FlightLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class FlightLog:
    """A log read back: ``data[:, i]`` is column ``FLIGHTLOG_HEADER[i]`` (NaN where empty)."""

    data: np.ndarray

    def col(self, name: str) -> np.ndarray:
        """One column by name."""
        return self.data[:, FLIGHTLOG_HEADER.index(name)]

    def cols(self, *names: str) -> np.ndarray:
        """Several columns stacked as (N, len(names))."""
        return np.column_stack([self.col(n) for n in names])

    def reference(self) -> np.ndarray:
        """(N, 3) intended position per row: ``ref_*`` where logged, else the setpoint ``sp_*``."""
        ref = self.cols("ref_x", "ref_y", "ref_z")
        sp = self.cols("sp_x", "sp_y", "sp_z")
        return np.where(np.isfinite(ref), ref, sp)


def read_flight_log(path: str | Path) -> FlightLog:
    """Read a log CSV written by :class:`FlightLogWriter` (empty fields become NaN)."""
    p = Path(path)
    if not p.is_file():
        raise UserError(f"flight log {p} not found: check the path")
    lines = p.read_text(encoding="utf-8").splitlines()
    if not lines:
        raise UserError(f"flight log {p} is empty")
    names = lines[0].split(",")
    require_columns(names, FLIGHTLOG_HEADER[:-REF_COLUMNS], f"flight log {p}")
    idx = [names.index(c) if c in names else -1 for c in FLIGHTLOG_HEADER]
    rows = []
    for ln in lines[1:]:
        parts = ln.split(",")
        if len(parts) != len(names):
            break  # a row cut short by an abort: keep everything before it
        try:
            rows.append([float(parts[i]) if i >= 0 and parts[i] != "" else math.nan for i in idx])
        except ValueError:
            break
    if not rows:
        raise UserError(f"flight log {p} has no complete rows")
    return FlightLog(np.array(rows))


__all__ = [
    "FLIGHTLOG_HEADER",
    "MODES",
    "FlightLogWriter",
    "FlightLog",
    "read_flight_log",
]
