"""In-process backend: the flight sequence drives a virtual Crazyflie directly, in simulated time.

The vehicle is ``magnasketch.sim.vehicle.VirtualCrazyflie`` (tests also use a kinematic double with
the same interface, ``tests/doubles/standin.py``). Setpoints go through the same
int16 quantisation as over the radio; time advances only when the sequence waits, so a flight runs
as fast as the simulator.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.board import BoardPose
from magnasketch.config import Config
from magnasketch.crtp.codec import quantize_full_state
from magnasketch.errors import UserError
from magnasketch.flight.backend import Telemetry, telemetry_row
from magnasketch.flight.rounding import cflib_values
from magnasketch.flightlog import MODES


def make_vehicle(cfg: Config, **kw: Any) -> Any:
    """The virtual Crazyflie (:class:`magnasketch.sim.vehicle.VirtualCrazyflie`)."""
    from magnasketch.sim.vehicle import VirtualCrazyflie

    return VirtualCrazyflie(cfg, **kw)


def estimate_telemetry(vehicle: Any, t_s: float) -> Telemetry:
    """Telemetry (board frame) from a virtual Crazyflie's ``estimate()`` and ``motors()``."""
    e = vehicle.estimate()
    g = e.get
    return Telemetry(
        t_s=t_s,
        pos=np.array([e["stateEstimate.x"], e["stateEstimate.y"], e["stateEstimate.z"]]),
        vel=np.array(
            [g("stateEstimate.vx", 0.0), g("stateEstimate.vy", 0.0), g("stateEstimate.vz", 0.0)]
        ),  # fmt: skip
        quat_xyzw=np.array(
            [
                g("stateEstimate.qx", 0.0),
                g("stateEstimate.qy", 0.0),
                g("stateEstimate.qz", 0.0),
                g("stateEstimate.qw", 1.0),
            ]
        ),  # fmt: skip
        var=np.array([g(f"kalman.var{a}", math.nan) for a in "XYZ"]),
        vbat=float(g("pm.vbat", math.nan)),
        motors=np.asarray(vehicle.motors(), float),
        lh_status=float(g("lighthouse.status", math.nan)),
        lh_active=float(g("lighthouse.bsActive", math.nan)),
        supervisor=float(vehicle.supervisor_info()),
    )


class SimBackend:
    """The :class:`magnasketch.flight.backend.Backend` over an in-process virtual Crazyflie."""

    name = "sim"

    def __init__(self, vehicle: Any, board: BoardPose | None = None) -> None:
        self.vehicle = vehicle
        self.board = board or BoardPose()

    def connect(self) -> None:
        """Nothing to open."""

    def close(self) -> None:
        """Nothing to close."""

    def clock(self) -> float:
        """Simulated time (s)."""
        return float(self.vehicle.t)

    def sleep_until(self, t_s: float) -> None:
        """Advance the simulation to ``t_s``."""
        dt = t_s - float(self.vehicle.t)
        if dt > 1e-9:
            self.vehicle.advance(dt)

    def telemetry(self) -> Telemetry:
        """The estimate now."""
        return estimate_telemetry(self.vehicle, self.clock())

    def link_error(self) -> str | None:
        """Never: there is no link."""
        return None

    def set_param(self, name: str, value: float) -> None:
        """Set a firmware parameter."""
        self.vehicle.set_param(name, value)

    def send_full_state(self, pos, vel, acc, quat_xyzw, rates_radps) -> None:  # noqa: ANN001
        """Full-state setpoint, rounded and quantised as :class:`CflibBackend` and cflib do."""
        self.vehicle.setpoint_full_state(
            *quantize_full_state(cflib_values(pos), cflib_values(vel), cflib_values(acc),
                                 quat_xyzw, rates_radps)  # fmt: skip
        )

    def notify_setpoint_stop(self, remain_valid_ms: int) -> None:
        """Hand priority back to the high-level commander."""
        self.vehicle.notify_setpoint_stop(remain_valid_ms)

    def hl_land(self, z_m: float, duration_s: float) -> None:
        """High-level landing, keeping the current yaw."""
        self.vehicle.hl_land(z_m, duration_s, None)

    def hl_stop(self) -> None:
        """High-level stop."""
        self.vehicle.hl_stop()

    def get_param(self, name: str) -> float | None:
        """A firmware parameter, or None if the vehicle has none of that name."""
        try:
            return float(self.vehicle.get_param(name))
        except KeyError:
            return None

    def supervisor_info(self) -> int | None:
        """The vehicle's supervisor bitfield."""
        return int(self.vehicle.supervisor_info())

    def arm(self, do_arm: bool) -> None:
        """Arming request to the vehicle's supervisor."""
        self.vehicle.arm(do_arm)

    def dropped_log_packets(self) -> int:
        """None are lost: there is no link."""
        return 0

    def write_ink(self, png: Path, log_csv: Path) -> bool:
        """The simulated board's ink image."""
        self.vehicle.render_png(png)
        return True

    def swap_battery(self) -> None:
        """Between the parts of a drawing: the virtual drone gets a fully charged battery."""
        self.vehicle.swap_battery()

    def can_upload(self) -> bool:
        """The simulated high-level commander runs uploaded polynomials."""
        return True

    def start_uploaded(self, pieces: list) -> None:  # noqa: ANN001
        """Upload piecewise polynomials (board frame) and start them on the high-level commander
        (simulated: instant; the board pose must be the identity, as for the built-in drone)."""
        if self.board.map_m or any(self.board.origin_m) or self.board.yaw_rad:
            raise UserError("uploaded trajectories are simulated in the board frame only")
        self.vehicle.hl_start_trajectory([(p.duration_s, p.coef) for p in pieces])

    def log_row(self, mode: int, t_s: float, sp_pos, sp_vel, tel) -> list[float]:  # noqa: ANN001
        """The simulator's full row (true state, contact, ink), on the sequence's time base."""
        try:
            row = list(self.vehicle.log_row(MODES[mode]))
        except (AttributeError, NotImplementedError):
            return telemetry_row(mode, t_s, sp_pos, sp_vel, tel)
        row[0] = t_s
        for i in range(3):
            if math.isnan(row[2 + i]) and not math.isnan(sp_pos[i]):
                row[2 + i] = float(sp_pos[i])
        return row
