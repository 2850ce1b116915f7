"""Simulator settings (owned by the simulator stage)."""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class SimConfig:
    """Virtual Crazyflie, sensors and board."""

    physics_hz: float = fld(1000.0, "Hz", "rigid-body integration rate")
    controller: str = fld("pid", "", "onboard controller: 'pid' or 'mellinger'")
    noise: str = fld("lighthouse", "", "position estimate noise: 'lighthouse' or 'none'")
    seed: int = fld(0, "", "random seed")
    ink_width_m: float = fld(0.001, "m", "width of the line the stylus leaves")
    ink_resolution_m: float = fld(0.0005, "m", "board image pixel size")
