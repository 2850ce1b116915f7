"""The thrust feed-forward that makes an identified drone push and hover as the model does.

The onboard controllers turn a force into motor PWM with a fixed scale: the Mellinger
``PWM = ctrlMel.massThrust x F`` per motor (F the total force in N), the PID
``PWM = posCtlPid.thrustBase + ...``. On a drone whose propellers give ``s`` times the configured
curve (``identify``'s thrust scale), that scale is wrong by about ``1/s``, more than the
Mellinger's small z integral can take out, so touch-down, pressure and lift would hinge on the
feed-forward (measured in docs/identify.md).

Writing the corrected scale before each flight (``flight.mellinger_mass_thrust``,
``flight.thrust_base_pwm``) gives the drone the force the model expects at hover: the PWM ``r'``
per motor with ``s * poly(r') = poly(r0)``, where ``r0`` is the configured scale's PWM at the
weight and ``poly`` the configured motor curve (N per motor of the PWM ratio).
"""

from __future__ import annotations

import math

from magnasketch.config import Config

G = 9.81


def _solve_ratio(a: float, b: float, c: float, thrust_N: float) -> float:
    """PWM ratio r >= 0 with ``a r^2 + b r + c = thrust_N``."""
    f = thrust_N - c
    if abs(a) < 1e-12:
        return f / b
    return (-b + math.sqrt(max(b * b + 4 * a * f, 0.0))) / (2 * a)


def matched_pwm(pwm: float, scale: float, poly: tuple[float, float, float]) -> float:
    """The PWM at which motors ``scale`` times ``poly`` give what ``poly`` gives at ``pwm``."""
    a, b, c = poly
    r0 = pwm / 65535.0
    want = a * r0 * r0 + b * r0 + c
    return 65535.0 * _solve_ratio(scale * a, scale * b, scale * c, want)


def feed_forward_keys(scale: float, cfg: Config, mass_kg: float,
                      drone_params: dict[str, float | None]) -> dict[str, tuple[float, str]]:  # fmt: skip
    """``flight`` keys -> (value, note) that correct the drone's feed-forward for ``scale``.
    Empty for a linear motor model or a scale within 0.5 % of 1. ``mass_kg``: the total mass
    the Mellinger is told (``ctrlMel.mass``); ``drone_params``: the values read off the drone
    (``ctrlMel.massThrust``, ``posCtlPid.thrustBase``), else the configured ones are used."""
    if cfg.sim.motor_model != "quadratic" or abs(scale - 1.0) < 0.005:
        return {}
    poly = tuple(float(v) for v in cfg.sim.motor_thrust_poly_N)
    out: dict[str, tuple[float, str]] = {}

    def read(name: str, configured: float) -> float:
        v = drone_params.get(name)
        return float(v) if v is not None and math.isfinite(v) and v > 0 else configured

    mel_mass = cfg.flight.mellinger_mass_kg if cfg.flight.mellinger_mass_kg > 0 else mass_kg
    m0 = cfg.flight.mellinger_mass_thrust or read("ctrlMel.massThrust", cfg.sim.mel_mass_thrust)
    if m0 > 0:
        pwm0 = m0 * mel_mass * G
        m1 = m0 * matched_pwm(pwm0, scale, poly) / pwm0  # type: ignore[arg-type]
        out["mellinger_mass_thrust"] = (
            round(m1, 1),
            f"ctrlMel.massThrust {m0:.0f} corrected for the thrust scale {scale:.4f} at hover",
        )
    t0 = cfg.flight.thrust_base_pwm or read("posCtlPid.thrustBase", cfg.sim.thrust_base_pwm)
    if t0 > 0:
        out["thrust_base_pwm"] = (
            float(round(matched_pwm(t0, scale, poly))),  # type: ignore[arg-type]
            f"posCtlPid.thrustBase {t0:.0f} corrected for the thrust scale {scale:.4f}",
        )
    return out
