"""What the flight checks and sets on the drone before take-off, and puts back after landing.

- :func:`wait_estimator`: reset the Kalman filter and wait until its *position* variances
  (``kalman.varX/varY/varZ``) are small and steady over ``flight.estimator_settle_s`` and, with a
  Lighthouse deck, the base stations are in use (``lighthouse.status`` 2, ``bsActive`` non-zero).
  The velocity variances ``kalman.varPX..`` are small right after a reset even with no positioning
  at all, so they prove nothing.
- :class:`ParamPlan`: the firmware parameters the flight writes (controller, Mellinger mass and
  xy position / roll-pitch gains, PID thrust base), the values found on the drone, the gains the learning assumed, and the
  restore after the flight.
- Supervisor bits of ``supervisor.info`` and :func:`supervisor_problem`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.firmware.interface import CONTROLLERS
from magnasketch.firmware.supervisor import (  # the supervisor.info bits (supervisor.c)
    CAN_BE_ARMED,
    CAN_FLY,
    IS_ARMED,
    IS_CRASHED,
    IS_FLYING,
    IS_LOCKED,
    IS_TUMBLED,
)
from magnasketch.flight.backend import Backend, Telemetry

STEADY_SHARE = 0.1
"""The position variances must vary less than this share of the limit while settling."""


MEL_XY_GAINS = ("kp_xy", "kd_xy", "ki_xy", "i_range_xy")
"""``ctrlMel.*`` names of ``flight.mellinger_xy_gains``, in its order."""
MEL_Z_GAINS = ("kp_z", "kd_z", "ki_z", "i_range_z")
"""``ctrlMel.*`` names of ``flight.mellinger_z_gains``, in its order."""
MEL_ATT_GAINS = ("kR_xy", "kw_xy")
"""``ctrlMel.*`` names of ``flight.mellinger_att_gains``, in its order."""

ASSUMED_GAINS: dict[str, tuple[str, int]] = {
    **{f"ctrlMel.{n}": ("mel_pos_xy", i) for i, n in enumerate(("kp_xy", "kd_xy", "ki_xy",
                                                                 "i_range_xy"))},
    **{f"ctrlMel.{n}": ("mel_pos_z", i) for i, n in enumerate(("kp_z", "kd_z", "ki_z",
                                                                "i_range_z"))},
    **{f"ctrlMel.{n}": ("mel_att_xy", i) for i, n in enumerate(("kR_xy", "kw_xy", "ki_m_xy",
                                                                 "i_range_m_xy", "kd_omega_rp"))},
    **{f"ctrlMel.{n}": ("mel_att_z", i) for i, n in enumerate(("kR_z", "kw_z", "ki_m_z",
                                                                "i_range_m_z"))},
    "ctrlMel.massThrust": ("mel_mass_thrust", -1),
    "posCtlPid.xKp": ("pid_pos_xy", 0),
    "posCtlPid.yKp": ("pid_pos_xy", 0),
    "posCtlPid.zKp": ("pid_pos_z", 0),
    "posCtlPid.zKi": ("pid_pos_z", 1),
}  # fmt: skip
"""Onboard gains the simulator (and so the learned setpoints) assumes: parameter -> sim field."""


def supervisor_problem(bits: int) -> str | None:
    """Why a drone with this ``supervisor.info`` cannot take off (None: it can, maybe once armed)."""
    if bits & IS_LOCKED:
        return "the drone is locked after a crash or an emergency stop: reboot it"
    if bits & IS_CRASHED:
        return "the drone reports a crash: put it upright, then send a crash recovery or reboot it"
    if bits & IS_TUMBLED:
        return "the drone is tumbled: put it upright on the board"
    if bits & IS_FLYING:
        return "the drone reports that it is already flying"
    if not bits & (CAN_FLY | CAN_BE_ARMED):
        return "the supervisor says it cannot fly (check the battery, the deck and the estimator)"
    return None


def needs_arming(bits: int) -> bool:
    """True when the motors must be armed before they run (firmware that requires arming)."""
    return not bits & IS_ARMED and not bits & CAN_FLY


def ready_to_fly(bits: int) -> bool:
    """Armed (or auto-armed) and past the supervisor's arming state."""
    return bool(bits & CAN_FLY)


@dataclass
class ParamPlan:
    """Parameters to write (name -> value), what the drone held, and warnings about gains."""

    writes: dict[str, float]
    found: dict[str, float | None] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @classmethod
    def for_flight(cls, cfg: Config, controller: str, tuned: bool = True) -> ParamPlan:
        """What the flight needs on the drone for ``controller`` ('pid' or 'mellinger');
        ``tuned``: also our Mellinger gains (``flight.mellinger_xy_gains``, ``_att_gains``; off
        for the paper's profiles, which flew the firmware's)."""
        flight_cfg = cfg.flight
        writes: dict[str, float] = {"stabilizer.controller": float(CONTROLLERS[controller])}
        if flight_cfg.thrust_base_pwm > 0:
            writes["posCtlPid.thrustBase"] = float(int(round(flight_cfg.thrust_base_pwm)))
        if controller == "mellinger":
            mass = flight_cfg.mellinger_mass_kg
            mass = mass if mass > 0 else cfg.model.mass_kg
            writes["ctrlMel.mass"] = float(mass)
            if flight_cfg.mellinger_mass_thrust > 0:
                writes["ctrlMel.massThrust"] = float(flight_cfg.mellinger_mass_thrust)
            for names, gains in ((MEL_XY_GAINS, flight_cfg.mellinger_xy_gains if tuned else ()),
                                 (MEL_Z_GAINS, flight_cfg.mellinger_z_gains),
                                 (MEL_ATT_GAINS, flight_cfg.mellinger_att_gains if tuned else ())):  # fmt: skip
                writes.update({f"ctrlMel.{n}": float(g) for n, g in zip(names, gains, strict=False)})
        return cls(writes)

    def read(self, backend: Backend, cfg: Config) -> None:
        """Read every parameter written or assumed; note gains that differ from the assumption."""
        self.found = {n: backend.get_param(n) for n in (*self.writes, *ASSUMED_GAINS)}
        self.warnings = []
        sim_cfg = cfg.sim
        for name, (attr, i) in ASSUMED_GAINS.items():
            have = self.found.get(name)
            if have is None or name in self.writes:
                continue
            want = getattr(sim_cfg, attr)
            want = float(want[i] if i >= 0 else want)
            if want == 0 and attr == "mel_mass_thrust":
                continue  # 0 = matched to the motor curve in the simulator: nothing to compare
            if not math.isclose(have, want, rel_tol=1e-3, abs_tol=1e-6):
                self.warnings.append(
                    f"the drone's {name} is {have:g}, the simulator (and the learned setpoints) "
                    f"assumed {want:g} (sim.{attr}): restore the default or set sim.{attr}"
                )

    def lines(self) -> list[str]:
        """One line per parameter: the value found and the one the flight will write."""
        out = []
        for name, value in self.writes.items():
            have = self.found.get(name)
            found = "absent" if have is None else f"{have:g}"
            out.append(f"parameter {name}: found {found}, will set {value:g}")
        return out + [f"warning: {w}" for w in self.warnings]

    def write(self, backend: Backend) -> None:
        """Write, then read back every value (UserError if the drone holds something else)."""
        for name, value in self.writes.items():
            if self.found.get(name) is None and name != "stabilizer.controller":
                raise UserError(f"the drone has no parameter {name}: update its firmware")
            backend.set_param(name, value)
            back = backend.get_param(name)
            if back is not None and not math.isclose(back, value, rel_tol=1e-4, abs_tol=1e-6):
                raise UserError(f"the drone holds {name} = {back:g} after setting {value:g}")

    def restore(self, backend: Backend) -> list[str]:
        """Write back what the drone held before; returns what was restored."""
        done = []
        for name, value in self.writes.items():
            old = self.found.get(name)
            if old is None or math.isclose(old, value, rel_tol=1e-6, abs_tol=1e-9):
                continue
            backend.set_param(name, old)
            done.append(f"{name} = {old:g}")
        return done


def positioning_ok(tel: Telemetry, var_max_m2: float) -> str | None:
    """Why this sample shows no usable position fix (None: it does)."""
    if not np.all(np.isfinite(tel.var)):
        return "no position variance reported (kalman.varX/varY/varZ)"
    if math.isfinite(tel.lh_active) and int(tel.lh_active) == 0:
        return "no Lighthouse base station in view (lighthouse.bsActive = 0)"
    if math.isfinite(tel.lh_status) and int(tel.lh_status) != 2:
        return f"the Lighthouse deck is not estimating (lighthouse.status = {int(tel.lh_status)})"
    worst = float(np.max(tel.var))
    if worst >= var_max_m2:
        return f"position variance {worst:.2g} m^2 > {var_max_m2:g}"
    return None


def wait_estimator(
    backend: Backend,
    cfg: Config,
    tick: Callable[[], Telemetry],
    keep_waiting: Callable[[], bool] = lambda: True,
) -> Telemetry:
    """Reset the estimator and wait until the position fix has been good for
    ``flight.estimator_settle_s`` (steady variances too). ``tick`` waits for and returns the next
    sample. Raises UserError, with the last reason, after ``flight.estimator_timeout_s``."""
    flight_cfg = cfg.flight
    backend.set_param("kalman.resetEstimation", 1)
    tick()
    backend.set_param("kalman.resetEstimation", 0)
    t_end = backend.clock() + flight_cfg.estimator_timeout_s
    good_since: float | None = None
    var_lo = var_hi = np.zeros(3)
    why = "no telemetry"
    tel = tick()
    while keep_waiting():
        tel = tick()
        why = positioning_ok(tel, flight_cfg.estimator_var_max_m2) or ""
        now = backend.clock()
        if why:
            good_since = None
        elif good_since is None:
            good_since, var_lo, var_hi = now, tel.var.copy(), tel.var.copy()
        else:
            var_lo, var_hi = np.minimum(var_lo, tel.var), np.maximum(var_hi, tel.var)
            if np.any(var_hi - var_lo >= STEADY_SHARE * flight_cfg.estimator_var_max_m2):
                good_since = None
            elif now - good_since >= flight_cfg.estimator_settle_s:
                return tel
        if now > t_end:
            raise UserError(
                f"position estimator not converged after {flight_cfg.estimator_timeout_s:g} s ({why}): "
                "check the positioning system (base stations visible, drone still) and retry"
            )
    return tel
