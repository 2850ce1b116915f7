"""Battery settings: how long one battery flies, the reserve kept, parts and the parking spot.

The voltage model itself is the simulator's (``[sim] battery_*``) and the threshold the flight
lands at is ``flight.min_battery_V``; :mod:`magnasketch.planning.battery` combines them.
"""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class BatteryConfig:
    """One battery per part of a drawing longer than a battery."""

    capacity_mAh: float = fld(250.0, "mAh", "the Crazyflie 2.1's stock 1S LiPo")
    nominal_V: float = fld(3.7, "V", "the cell's nominal voltage (energy = capacity x this)")
    bare_flight_s: float = fld(
        420.0, "s", "hover time of a bare Crazyflie 2.1 on a full battery (Bitcraze: 7 min)"
    )
    bare_mass_kg: float = fld(0.027, "kg", "mass of the bare Crazyflie 2.1 that flies bare_flight_s")
    reserve: float = fld(
        0.2,
        "1",
        "share of the time to flight.min_battery_V kept in reserve: a part flies at most "
        "(1 - reserve) of it, take-off and landing included",
    )
    max_parts: int = fld(
        6, "", "refuse drawings that need more batteries than this (before anything is computed)"
    )
    parking_xy_m: tuple[float, float] = fld(
        (0.0, -0.25),
        "m",
        "board frame: where a drawing in parts takes off and lands, off the board (the battery "
        "is swapped there)",
    )
    resume_tolerance_m: float = fld(
        0.03,
        "m",
        "after a swap the estimate must be this close to where the last part landed before the "
        "next part takes off (a moved drone, board or positioning system would not join the ink)",
    )
