"""The firmware's parameter table: names, C types, defaults, the persistent flag, stored values.

The parameters the virtual Crazyflie knows, as the firmware declares them (``PARAM_ADD``):
``stabilizer.controller`` and ``stabilizer.stop`` (``controller.c``, ``supervisor.c``),
``commander.enHighLevel``, ``kalman.resetEstimation``, the position PID's ``posCtlPid.*``
(``position_controller_pid.c``, ``PARAM_PERSISTENT``) and every ``ctrlMel.*`` gain of
``controller_mellinger.c`` (``PARAM_PERSISTENT``). Defaults come from the simulator config (the
stock firmware values). Writes are cast to the C type (integers truncated; out of range is a
``ValueError``). A persistent parameter's value can be stored ("EEPROM"): a reboot restores the
defaults and then the stored values, as the firmware does at start-up.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from magnasketch.config.sim import SimConfig
from magnasketch.firmware.mellinger import N_MEL_GAINS, mellinger_gains

INT_RANGE = {"uint8": (0, 255), "uint16": (0, 65535), "uint32": (0, 2**32 - 1)}

MEL_GAIN_NAMES = (
    "kp_xy", "kd_xy", "ki_xy", "i_range_xy", "kp_z", "kd_z", "ki_z", "i_range_z",
    "kR_xy", "kw_xy", "ki_m_xy", "i_range_m_xy", "kd_omega_rp", "kR_z", "kw_z", "ki_m_z",
    "i_range_m_z", "mass", "massThrust",
)  # fmt: skip
"""``ctrlMel.*`` names in the order of :mod:`magnasketch.firmware.mellinger`'s gains vector."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: ``group.name``, C type ('uint8', 'uint16', 'uint32' or 'float'), flags."""

    name: str
    ctype: str
    persistent: bool = False
    readonly: bool = False


PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("stabilizer.controller", "uint8"),
    ParamSpec("stabilizer.stop", "uint8"),
    ParamSpec("commander.enHighLevel", "uint8"),
    ParamSpec("kalman.resetEstimation", "uint8"),
    *(ParamSpec(f"posCtlPid.{n}", "float", True) for n in ("xKp", "xKi", "yKp", "yKi", "zKp",
                                                           "zKi")),
    ParamSpec("posCtlPid.thrustBase", "uint16", True),
    ParamSpec("posCtlPid.thrustMin", "uint16", True),
    *(ParamSpec(f"ctrlMel.{n}", "float", True) for n in MEL_GAIN_NAMES),
)  # fmt: skip
"""Every parameter of the virtual Crazyflie (the CRTP parameter TOC lists them in this order)."""

SPECS = {p.name: p for p in PARAM_SPECS}


def default_values(
    cfg: SimConfig,
    controller_id: int = 1,
    model_mass_kg: float = 0.0,
    hover_pwm_per_N: float = 0.0,
) -> dict[str, float]:
    """The value of every parameter after a boot. ``model_mass_kg`` / ``hover_pwm_per_N`` stand
    in for a config ``mel_mass_kg`` / ``mel_mass_thrust`` of 0 (see :func:`mellinger_gains`)."""
    mel = mellinger_gains(cfg, model_mass_kg, hover_pwm_per_N)
    out = {
        "stabilizer.controller": float(controller_id),
        "stabilizer.stop": 0.0,
        "commander.enHighLevel": 1.0,
        "kalman.resetEstimation": 0.0,
        "posCtlPid.xKp": cfg.pid_pos_xy[0],
        "posCtlPid.xKi": cfg.pid_pos_xy[1],
        "posCtlPid.yKp": cfg.pid_pos_xy[0],
        "posCtlPid.yKi": cfg.pid_pos_xy[1],
        "posCtlPid.zKp": cfg.pid_pos_z[0],
        "posCtlPid.zKi": cfg.pid_pos_z[1],
        "posCtlPid.thrustBase": cfg.thrust_base_pwm,
        "posCtlPid.thrustMin": cfg.thrust_min_pwm,
    }
    out.update({f"ctrlMel.{n}": float(mel[i]) for i, n in enumerate(MEL_GAIN_NAMES)})
    return {k: cast(k, v) for k, v in out.items()}


def mellinger_gains_from(values: dict[str, float]) -> np.ndarray:
    """The Mellinger gains vector the controller runs with, from the ``ctrlMel.*`` values."""
    g = np.array([values[f"ctrlMel.{n}"] for n in MEL_GAIN_NAMES], float)
    assert len(g) == N_MEL_GAINS
    return g


def cast(name: str, value: float) -> float:
    """``value`` as the firmware stores it in ``name``'s C type (KeyError, ValueError)."""
    ctype = SPECS[name].ctype
    v = float(value)
    if ctype == "float":
        return float(struct.unpack("<f", struct.pack("<f", v))[0]) if math.isfinite(v) else v
    lo, hi = INT_RANGE[ctype]
    if not math.isfinite(v) or not lo <= int(v) <= hi:
        raise ValueError(f"{name} is a {ctype}: {value} is out of range {lo}..{hi}")
    return float(int(v))


class ParamTable:
    """Current values, defaults and stored (persistent) values of :data:`PARAM_SPECS`."""

    def __init__(self, defaults: dict[str, float]) -> None:
        self.defaults = dict(defaults)
        self.values = dict(defaults)
        self.stored: dict[str, float] = {}

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def get(self, name: str) -> float:
        """The current value (KeyError for unknown names)."""
        return self.values[name]

    def set(self, name: str, value: float) -> float:
        """Write ``value`` (cast to the C type); returns what is held now."""
        if name not in self.values:
            raise KeyError(f"unknown parameter {name}")
        self.values[name] = cast(name, value)
        return self.values[name]

    def store(self, name: str) -> bool:
        """Store the current value of a persistent parameter; False if it is not persistent."""
        if name not in self.values or not SPECS[name].persistent:
            return False
        self.stored[name] = self.values[name]
        return True

    def clear(self, name: str) -> bool:
        """Forget the stored value; False if the parameter is not persistent."""
        if name not in self.values or not SPECS[name].persistent:
            return False
        self.stored.pop(name, None)
        return True

    def state(self, name: str) -> tuple[bool, float, float | None]:
        """(is stored, default value, stored value or None) of a persistent parameter."""
        if name not in self.values or not SPECS[name].persistent:
            raise KeyError(f"{name} is not a persistent parameter")
        return name in self.stored, self.defaults[name], self.stored.get(name)

    def reboot(self) -> None:
        """Back to the defaults, then the stored values (what a boot loads)."""
        self.values = {**self.defaults, **self.stored}
