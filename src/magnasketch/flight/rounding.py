"""Values handed to cflib's full-state setpoint so that its truncation yields the rounded value.

cflib encodes positions, velocities and accelerations as ``int(v * 1000)``: truncation toward
zero, up to 1 mm (mm/s, mm/s^2) of bias per axis and a 2 mm dead band around zero. Sending
``(n +- 0.5) / 1000`` with ``n = round(v * 1000)`` makes the truncation land on ``n``.
"""

from __future__ import annotations

import numpy as np

INT16_MAX = 32767


def cflib_values(v: np.ndarray) -> np.ndarray:
    """``v`` (SI units) moved so that ``int(x * 1000)`` equals ``round(v * 1000)``, clipped to
    the int16 range."""
    n = np.clip(np.rint(np.asarray(v, float) * 1000.0), -INT16_MAX, INT16_MAX)
    return (n + 0.5 * np.sign(n)) / 1000.0
