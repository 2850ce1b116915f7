"""Reference timing and pen-lift settings (owned by the planning stage)."""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class PlanningConfig:
    """Speed profile and pen lifts of the timed reference."""

    dt_s: float = fld(0.01, "s", "reference sample period")
    speed_mps: float = fld(0.1, "m/s", "maximum drawing speed")
    accel_mps2: float = fld(0.5, "m/s^2", "maximum acceleration along the path")
    transit_speed_mps: float = fld(0.15, "m/s", "pen-up travel speed")
    lift_height_m: float = fld(0.02, "m", "stylus lift between strokes")
    preload_m: float = fld(0.002, "m", "how far the reference presses into the board while drawing")
    dwell_s: float = fld(0.2, "s", "pause after touching down so contact settles")
