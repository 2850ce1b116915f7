"""How long one battery flies a plan: the simulator's battery model and the flight's threshold.

The simulator's cell (``[sim]``): at rest ``battery_full_V``, falling ``battery_sag_Vps`` per second
the motors run, minus ``battery_load_V`` times the mean motor PWM ratio. The flight lands once it
reads below ``flight.min_battery_V`` for ``flight.battery_sustain_s``. So at a steady PWM ratio r
the threshold comes after ``(full - min - load r) / sag`` seconds of motor time; this module
predicts that with r the hover's (drawing in contact needs the same thrust: the stylus arm and
the board take up the magnet's pull), and keeps ``battery.reserve`` of it back.

The default ``sim.battery_sag_Vps`` is not free: it is the one for which that time equals a
Crazyflie 2.1's on its 250 mAh cell carrying the stylus. Bitcraze's bare drone (27 g) hovers about
7 minutes; hover power grows as mass^1.5 (momentum theory: P = T^1.5 / sqrt(2 rho A)), so the
drone with the stylus (33.9 g in ``cf21``) hovers 7 min x (27 / 33.9)^1.5 = 5.0 min
(:meth:`BatteryModel.physical_flight_s`; a test keeps the two within 5 %). Energy comes from the
same figures: the cell's capacity x nominal voltage drained in the bare drone's 7 minutes sets the
bare hover power (7.9 W), scaled by mass^1.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from magnasketch.config import Config, SimConfig
from magnasketch.errors import UserError


def pwm_ratio(sim: SimConfig, kt_N: float, thrust_N: float) -> float:
    """Motor PWM ratio in [0, 1] at which four motors give ``thrust_N`` (N) in total: the
    simulator's motor curve (:func:`magnasketch.firmware.power.hover_pwm`, without importing the
    firmware's compiled kernels, so that a refusal stays instant)."""
    if sim.motor_model != "quadratic":
        return thrust_N / (4 * kt_N)
    a, b, c = sim.motor_thrust_poly_N
    f = thrust_N / 4 - c
    return float((-b + math.sqrt(b * b + 4 * a * f)) / (2 * a))


@dataclass(frozen=True)
class BatteryModel:
    """One battery: volts (V), seconds of motor time (s), energy (J), PWM ratios in [0, 1]."""

    full_V: float
    sag_Vps: float
    load_V: float
    low_V: float
    load: float
    """mean motor PWM ratio the prediction uses (the larger of hover and drawing)"""
    capacity_J: float
    power_W: float
    """hover power of this drone (W)"""
    physical_flight_s: float
    """the hover time a 250 mAh Crazyflie 2.1 of this mass has (s), from Bitcraze's figure"""
    reserve: float

    @classmethod
    def from_config(cfg_cls, cfg: Config) -> BatteryModel:
        """The battery of ``cfg``'s drone (``[sim]`` cell, ``[battery]``, ``flight.min_battery_V``)."""
        b, s, m = cfg.battery, cfg.sim, cfg.model
        if not 0.0 <= b.reserve < 0.9:
            raise UserError(f"battery.reserve must be in [0, 0.9), got {b.reserve!r}")
        if b.max_parts < 1:
            raise UserError(f"battery.max_parts must be at least 1, got {b.max_parts!r}")
        if not (b.capacity_mAh > 0 and b.bare_flight_s > 0 and b.bare_mass_kg > 0 and b.nominal_V > 0):
            raise UserError("battery.capacity_mAh, nominal_V, bare_flight_s and bare_mass_kg must be positive")
        if not s.battery_sag_Vps > 0:
            raise UserError(f"sim.battery_sag_Vps must be positive, got {s.battery_sag_Vps!r}")
        weight = m.mass_kg * m.gravity_mps2
        r_hover = pwm_ratio(s, m.kt_N, weight)
        # drawing: the stylus arm and the board's normal force take up the magnet's pull (the
        # contact equilibrium needs the hover thrust), except for the paper's constant force
        extra = m.paper_magnet_force_N if m.contact == "paper" else 0.0
        r_draw = pwm_ratio(s, m.kt_N, weight + extra)
        scale = (m.mass_kg / b.bare_mass_kg) ** 1.5
        capacity = b.capacity_mAh * 3.6 * b.nominal_V
        return cfg_cls(
            full_V=s.battery_full_V, sag_Vps=s.battery_sag_Vps, load_V=s.battery_load_V,
            low_V=cfg.flight.min_battery_V, load=float(min(max(r_hover, r_draw), 1.0)),
            capacity_J=capacity, power_W=capacity / b.bare_flight_s * scale,
            physical_flight_s=b.bare_flight_s / scale, reserve=b.reserve,
        )  # fmt: skip

    def voltage(self, motor_s: float, load: float | None = None) -> float:
        """The simulator's battery voltage (V) after ``motor_s`` s of motor time at PWM ``load``."""
        r = self.load if load is None else load
        return self.full_V - self.sag_Vps * motor_s - self.load_V * r

    @property
    def time_to_low_s(self) -> float:
        """Motor time (s) until the voltage reaches ``low_V`` at the predicted load."""
        return max((self.full_V - self.low_V - self.load_V * self.load) / self.sag_Vps, 0.0)

    @property
    def budget_s(self) -> float:
        """Motor time (s) one part may take: the time to ``low_V`` less the reserve."""
        return (1.0 - self.reserve) * self.time_to_low_s

    def energy_J(self, flight_s: float) -> float:
        """Energy (J) drawn in ``flight_s`` s of flight at hover power."""
        return self.power_W * flight_s

    def share(self, flight_s: float) -> float:
        """Share of the time to ``low_V`` that ``flight_s`` s use (1 = landing on low battery)."""
        return flight_s / self.time_to_low_s if self.time_to_low_s > 0 else math.inf

    def line(self) -> str:
        """One line: what a battery gives."""
        return (
            f"battery: {self.time_to_low_s / 60:.1f} min to {self.low_V:g} V at "
            f"{self.power_W:.1f} W ({self.capacity_J / 1e3:.2f} kJ cell), "
            f"{self.budget_s / 60:.1f} min per battery with {self.reserve * 100:.0f} % reserve"
        )
