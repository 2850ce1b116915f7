"""What the flight sequence needs from a drone: the :class:`Backend` protocol, and its telemetry.

Every backend takes and returns board-frame values (m, m/s, rad); a backend that talks to a
positioning system converts at its edge with :class:`magnasketch.board.BoardPose`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from magnasketch.board import BoardPose
from magnasketch.model.attitude import euler_deg_xyzw


@dataclass
class Telemetry:
    """The latest onboard estimate, board frame. ``t_s``: backend clock (s) when it arrived."""

    t_s: float
    pos: np.ndarray
    vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quat_xyzw: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    var: np.ndarray = field(default_factory=lambda: np.full(3, math.nan))
    """Kalman position variances ``kalman.varX/varY/varZ`` (m^2; NaN: not reported)."""
    vbat: float = math.nan
    motors: np.ndarray = field(default_factory=lambda: np.full(4, math.nan))
    truth: dict[str, float] | None = None
    """Virtual drone only, board frame: FLIGHTLOG_HEADER names true_*, tip_*, normal_force_N, ink."""
    lh_status: float = math.nan
    """``lighthouse.status``: 0 not receiving, 1 data missing, 2 estimating (NaN: no deck)."""
    lh_active: float = math.nan
    """``lighthouse.bsActive``: bitmap of the base stations in use (NaN: no Lighthouse deck)."""
    supervisor: float = math.nan
    """``supervisor.info`` bitfield (:mod:`magnasketch.firmware.supervisor`; NaN: not reported)."""


class LinkLost(Exception):
    """The radio/UDP link went silent or broke; the message says what was seen."""


class Backend(Protocol):
    """One drone, board frame. All methods return quickly except :meth:`sleep_until`."""

    name: str
    board: BoardPose

    def connect(self) -> None:
        """Open the link and start telemetry (raise UserError if no drone answers)."""

    def close(self) -> None:
        """Close the link. Only called once the drone is on the ground or unreachable."""

    def clock(self) -> float:
        """Current time (s) on this backend's clock (wall clock, or simulated time)."""

    def sleep_until(self, t_s: float) -> None:
        """Wait until ``clock() >= t_s`` (a simulator advances its time instead)."""

    def telemetry(self) -> Telemetry | None:
        """The latest telemetry, or None before the first sample."""

    def link_error(self) -> str | None:
        """A message if the link reported an error, else None."""

    def set_param(self, name: str, value: float) -> None:
        """Set a firmware parameter."""

    def get_param(self, name: str) -> float | None:
        """A firmware parameter's current value, or None if the drone has no such parameter."""

    def supervisor_info(self) -> int | None:
        """The supervisor's state bitfield now, or None if the firmware does not report one."""

    def arm(self, do_arm: bool) -> None:
        """Ask the supervisor to arm (or disarm) the motors."""

    def dropped_log_packets(self) -> int:
        """Log packets known to have been lost on the way so far (0 where there is no link)."""

    def send_full_state(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        acc: np.ndarray,
        quat_xyzw: np.ndarray,
        rates_radps: np.ndarray,
    ) -> None:
        """Low-level full-state setpoint (quaternion scalar last, body rates rad/s)."""

    def notify_setpoint_stop(self, remain_valid_ms: int) -> None:
        """Hand priority from low-level setpoints back to the high-level commander."""

    def hl_land(self, z_m: float, duration_s: float) -> None:
        """High-level landing to the board-frame height ``z_m``, keeping the current yaw (motors
        stop at the end): the normal landing, and the last resort when the link breaks."""

    def hl_stop(self) -> None:
        """Stop the high-level commander (motors off): only ever sent on the ground."""

    def write_ink(self, png: Path, log_csv: Path) -> bool:
        """Write the board's ink image where the drone is virtual (from the simulator's board,
        or from the stylus tip in the flight's log); False for a real drone."""

    def can_upload(self) -> bool:
        """True if :meth:`start_uploaded` can run a drawing on the high-level commander."""

    def start_uploaded(self, pieces: list) -> None:
        """Upload piecewise polynomials (board frame) and start them (simulated drones only)."""

    def log_row(
        self, mode: int, t_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, tel: Telemetry | None
    ) -> list[float]:
        """One :data:`magnasketch.flightlog.FLIGHTLOG_HEADER` row."""


def telemetry_row(
    mode: int, t_s: float, sp_pos: np.ndarray, sp_vel: np.ndarray, tel: Telemetry | None
) -> list[float]:
    """A log row from telemetry alone (true state, contact and ink unknown: NaN)."""
    nan = math.nan
    if tel is None:
        est = [nan] * 6
        rpy = (nan, nan, nan)
        motors = [nan] * 4
        vbat = nan
    else:
        est = [*tel.pos, *tel.vel]
        rpy = euler_deg_xyzw(tel.quat_xyzw)
        motors = list(tel.motors)
        vbat = tel.vbat
    tr = (tel.truth if tel is not None else None) or {}
    true = [tr.get(k, nan) for k in ("true_x", "true_y", "true_z", "true_qw", "true_qx",
                                     "true_qy", "true_qz")]  # fmt: skip
    contact = [tr.get(k, nan) for k in ("normal_force_N", "tip_x", "tip_y", "tip_z", "ink")]
    return [t_s, float(mode), *sp_pos, *sp_vel, *est, *true, *rpy, *motors, vbat, *contact]
