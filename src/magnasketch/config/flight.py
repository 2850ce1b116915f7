"""Real-flight settings (owned by the flight stage)."""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class FlightConfig:
    """Flight sequence, board placement in the positioning frame, and safety limits."""

    takeoff_height_m: float = fld(0.25, "m", "high-level take-off height above the start")
    takeoff_speed_mps: float = fld(0.5, "m/s", "high-level take-off speed")
    board_origin_m: tuple[float, float, float] = fld(
        (0.0, 0.0, 0.0), "m", "board centre in the positioning frame (z = drawing surface)"
    )
    board_yaw_rad: float = fld(0.0, "rad", "board x axis yaw in the positioning frame")
    volume_min_m: tuple[float, float, float] = fld((-1.0, -1.0, -0.05), "m", "flight volume min")
    volume_max_m: tuple[float, float, float] = fld((1.0, 1.0, 1.0), "m", "flight volume max")
    max_speed_mps: float = fld(1.0, "m/s", "refuse trajectories faster than this")
    max_tilt_deg: float = fld(20.0, "deg", "refuse trajectories tilting more than this")
    min_battery_V: float = fld(3.4, "V", "refuse to fly / land below this battery voltage")
    link_timeout_s: float = fld(1.0, "s", "no telemetry for this long counts as a lost link")
