"""The paper's way of flying: the settings of the flight sequence's ``paper`` profile.

The names match :class:`magnasketch.config.flight.FlightConfig` where they mean the same thing; the
rest (a high-level take-off and landing of fixed duration, the one-point height offset, the
high-level waypoint baseline, the host loop's overheads) exist only in this profile. Board frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class PaperConfig:
    """The paper's flight profile (its released scripts): high-level take-off, go_to the start,
    hold the first full-state setpoint, stream the rest at 100 Hz, high-level landing."""

    controller: str = fld("pid", "", "onboard controller the paper flew: 'pid' or 'mellinger'")
    takeoff_height_m: float = fld(0.25, "m", "high-level take-off to this height above the board")
    takeoff_duration_s: float = fld(2.0, "s", "high-level take-off duration")
    approach_height_m: float = fld(0.018, "m", "go_to the start this far above the board")
    goto_speed_mps: float = fld(0.2, "m/s", "speed of the go_to moves (cflib's duration rule)")
    settle_s: float = fld(1.0, "s", "wait after the take-off and after the approach")
    hold_s: float = fld(1.75, "s", "hold the first full-state setpoint this long")
    hold_height_m: float = fld(
        0.0,
        "m",
        "hold the first setpoint this far above its z, then step down to the drawing (the paper's "
        "scripts: 0.018, the go_to height; the HL baseline then also approaches at that height)",
    )
    land_duration_s: float = fld(2.0, "s", "high-level landing duration")
    waypoint_speed_mps: float = fld(0.075, "m/s", "HL baseline: go_to speed per waypoint")
    waypoint_overhead_s: float = fld(0.0, "s", "HL baseline: extra host time per waypoint")
    setpoint_overhead_s: float = fld(
        0.0, "s", "host time per full-state setpoint beyond the trajectory's step"
    )
