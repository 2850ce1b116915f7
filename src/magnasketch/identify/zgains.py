"""A softer height loop for a drone whose estimate and motors lag: so the stylus does not bounce.

The Mellinger's height loop (``ctrlMel.kp_z`` 1.25 N/m by default) presses the stylus through a
compliant arm (about 20 N/m) on the board. Each millisecond of lag in the loop, the estimate's
age and the motors' time constant, costs phase at the frequency where the drone bounces on that
spring; too much of it makes the stylus bounce (measured in docs/identify.md). The rule: for
a lag ``L = motor_tau + estimate_delay`` above 20 ms, ``kp_z = kp_z0 x 20 ms / L`` (at least
0.4), the other z gains kept.
"""

from __future__ import annotations

import math

from magnasketch.config import Config

LAG_FREE_S = 0.020
"""Up to this loop lag (s) the stock height gain is kept (the nominal drone: 15 ms)."""
KP_Z_MIN = 0.4


def z_gain_keys(motor_tau_s: float, estimate_delay_s: float, cfg: Config,
                drone_params: dict[str, float | None]) -> dict[str, tuple[list[float], str]]:  # fmt: skip
    """``{"mellinger_z_gains": (gains, note)}`` for the identified lags, or {} when the stock
    gain is kept. ``drone_params``: the drone's ``ctrlMel.*`` as read (else the configured
    ``sim.mel_pos_z``)."""
    lag = max(motor_tau_s, 0.0) + max(estimate_delay_s, 0.0)
    if not math.isfinite(lag) or lag <= LAG_FREE_S:
        return {}
    base = list(cfg.flight.mellinger_z_gains or cfg.sim.mel_pos_z)
    for i, name in enumerate(("kp_z", "kd_z", "ki_z", "i_range_z")):
        v = drone_params.get(f"ctrlMel.{name}")
        if not cfg.flight.mellinger_z_gains and v is not None and math.isfinite(v):
            base[i] = float(v)
    kp = max(base[0] * LAG_FREE_S / lag, KP_Z_MIN)
    if kp >= base[0]:
        return {}
    gains = [round(kp, 3), *base[1:]]
    return {"mellinger_z_gains": (gains, f"ctrlMel.kp_z {base[0]:g} -> {kp:.3g} for a loop lag "
                                         f"of {lag * 1e3:.0f} ms (motors + estimate)")}
