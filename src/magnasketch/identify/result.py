"""What the identification found, what it writes to the drone's TOML, and the report.

Each fitted parameter maps onto a configuration key the simulator (and so ``draw``'s learning)
reads; it is written only where the fit determined it (:data:`WRITE_IF`: standard error below a
share of the value, or below an absolute size), else the configured value stays and the report
says why.

Keys written (sections of :mod:`magnasketch.config`):

- ``sim.motor_thrust_poly_N``: the configured curve times the thrust scale;
- ``model.airframe_mass_kg``: only with a weighed mass (``--mass-kg``), less the stylus payload;
- ``sim.motor_tau_s``, ``sim.estimate_delay_s``;
- ``model.arm_k_vertical_Npm``, ``model.magnet_pull_N``, ``model.friction_mu``;
- ``sim.thrust_base_pwm`` and the ``sim`` gains the drone's parameters differ in (read, not fitted);
- ``flight.mellinger_mass_thrust`` and ``flight.thrust_base_pwm``: the controllers' thrust
  feed-forward corrected for the thrust scale (:mod:`magnasketch.identify.feedforward`), written
  to the drone before each flight so it hovers and presses as the model does;
- ``flight.mellinger_z_gains``: a softer height gain for a drone whose motors and estimate lag
  (:mod:`magnasketch.identify.zgains`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from magnasketch.config import Config
from magnasketch.identify.contact import ContactFit
from magnasketch.identify.feedforward import feed_forward_keys
from magnasketch.identify.fit import SIM_LOOP_DELAY_S, MotorFit
from magnasketch.identify.loop import AxisLoop
from magnasketch.identify.stats import Estimate
from magnasketch.identify.zgains import z_gain_keys

WRITE_IF: dict[str, tuple[float, float]] = {
    "thrust_scale": (0.05, math.inf),
    "motor_tau_s": (math.inf, 0.008),
    "estimate_delay_s": (math.inf, 0.008),
    "arm_k_vertical_Npm": (0.3, math.inf),
    "magnet_pull_N": (0.4, math.inf),
    "friction_mu": (0.3, math.inf),
}
"""Parameter -> (largest relative standard error, largest absolute one) to write it."""


@dataclass
class Identification:
    """Everything one identification produced (SI units; forces for ``mass_kg``)."""

    controller: str
    mass_kg: float
    mass_weighed: bool
    motors: MotorFit
    contact: ContactFit | None
    loops: list[AxisLoop]
    block_lag_s: float = 0.0
    drone_params: dict[str, float | None] = field(default_factory=dict)
    contact_error: str = ""

    def estimates(self) -> dict[str, Estimate]:
        """The fitted parameters under their key names."""
        m = self.motors
        out = {
            "thrust_scale": m.thrust_scale,
            "motor_tau_s": m.motor_tau_s,
            "estimate_delay_s": m.estimate_delay_s(self.controller, self.block_lag_s),
        }
        if self.contact is not None:
            c = self.contact
            out |= {
                "arm_k_vertical_Npm": c.arm_k_Npm,
                "magnet_pull_N": c.magnet_pull_N,
                "friction_mu": c.friction_mu,
            }
        return out

    def keys(self, cfg: Config) -> tuple[dict[str, dict[str, Any]], dict[tuple[str, str], str],
                                         list[str]]:  # fmt: skip
        """({section: {key: value}} to write, a note per key, lines for what is not written)."""
        est = self.estimates()
        out: dict[str, dict[str, Any]] = {"model": {}, "sim": {}, "flight": {}}
        notes: dict[tuple[str, str], str] = {}
        kept: list[str] = []

        def put(sec: str, key: str, value: Any, note: str) -> None:
            out[sec][key] = value
            notes[sec, key] = note

        for name, e in est.items():
            rel, ab = WRITE_IF[name]
            if not (math.isfinite(e.se) and (e.rel_se <= rel or e.se <= ab)):
                kept.append(f"{name}: {e.text()} not determined well enough; the configured value "
                            "stays")  # fmt: skip
                continue
            fitted = f"fitted {e.text()}"
            if name == "thrust_scale":
                if cfg.sim.motor_model == "quadratic":
                    poly = [float(c) * e.value for c in cfg.sim.motor_thrust_poly_N]
                    put("sim", "motor_thrust_poly_N", poly, f"thrust scale {fitted} x the "
                        f"configured curve {list(cfg.sim.motor_thrust_poly_N)}")  # fmt: skip
                    ff = feed_forward_keys(e.value, cfg, self.mass_kg, self.drone_params)
                    for key, (value, note) in ff.items():
                        put("flight", key, value, note)
                else:
                    put("model", "kt_N", cfg.model.kt_N * e.value, f"thrust scale {fitted}")
            elif name in ("motor_tau_s", "estimate_delay_s"):
                put("sim", name, round(max(e.value, 0.0), 4), fitted)
            else:
                put("model", name, e.value, fitted)
        lags = {k: est[k] for k in ("motor_tau_s", "estimate_delay_s")}
        if all(math.isfinite(e.se) and e.se <= WRITE_IF[k][1] for k, e in lags.items()):
            zk = z_gain_keys(lags["motor_tau_s"].value, lags["estimate_delay_s"].value, cfg,
                             self.drone_params)  # fmt: skip
            for key, (value, note) in zk.items():
                put("flight", key, value, note)
        if self.mass_weighed:
            put(
                "model",
                "airframe_mass_kg",
                self.mass_kg - cfg.model.payload_mass_kg,
                f"weighed total mass {self.mass_kg * 1e3:.2f} g less the stylus payload",
            )
        for (sec, key), (value, note) in drone_settings(self.drone_params, cfg).items():
            put(sec, key, value, note)
        return {k: v for k, v in out.items() if v}, notes, kept

    def lines(self) -> list[str]:
        """The report: what was fitted, with standard errors."""
        m, e = self.motors, self.estimates()
        mass = f"{self.mass_kg * 1e3:.2f} g {'weighed' if self.mass_weighed else 'configured'}"
        out = [
            f"thrust scale {m.thrust_scale.text()} for the {mass} (hover alone: "
            f"{m.hover_scale.text()}); the log sees thrust over mass only",
            f"motor time constant {m.motor_tau_s.text(1e3, 'ms')}",
            f"estimate delay {e['estimate_delay_s'].text(1e3, 'ms')} (the log's "
            f"{m.delay_s.text(1e3, 'ms')} less the simulator's own "
            f"{SIM_LOOP_DELAY_S[self.controller] * 1e3:.1f} ms"
            + (f" and the log blocks' {self.block_lag_s * 1e3:.1f} ms" if self.block_lag_s else "")
            + f"); force residual {m.rms_N * 1e3:.2f} mN RMS",
        ]
        c = self.contact
        if c is None:
            out.append(f"stylus: not fitted ({self.contact_error})")
        else:
            tilt = [math.degrees(math.atan2(f, self.mass_kg * 9.81)) for f in c.drag_force_N]
            out += [
                f"stylus touches at z = {c.contact_z_m.text(1e3, 'mm')} (estimate, board frame; "
                f"the magnet takes it at {c.snap_z_m * 1e3:.1f} mm)",
                f"arm stiffness {c.arm_k_Npm.text()}, magnet pull {c.magnet_pull_N.text(1e3, 'mN')}",
                f"friction coefficient {c.friction_mu.text()}: dragging costs "
                f"{c.drag_force_N[0] * 1e3:.1f} / {c.drag_force_N[1] * 1e3:.1f} mN "
                f"({tilt[0]:.2f} / {tilt[1]:.2f} deg of tilt) at normal forces "
                f"{c.normal_force_N[0] * 1e3:.0f} / {c.normal_force_N[1] * 1e3:.0f} mN",
            ]
        out += [f"closed loop ({self.controller}) {loop.line()}" for loop in self.loops]
        return out

    def as_json(self) -> dict[str, Any]:
        """For identify.json."""
        return {
            "controller": self.controller,
            "mass_kg": self.mass_kg,
            "mass_weighed": self.mass_weighed,
            "estimates": {k: asdict(v) for k, v in self.estimates().items()},
            "motors": asdict(self.motors),
            "contact": asdict(self.contact) if self.contact else None,
            "contact_error": self.contact_error,
            "loops": [asdict(lp) for lp in self.loops],
            "block_lag_s": self.block_lag_s,
            "drone_params": self.drone_params,
        }


READ_PARAMS: dict[str, tuple[str, int]] = {"posCtlPid.thrustBase": ("thrust_base_pwm", -1)}
"""Drone parameters read before the flight and carried to the simulator: name -> (sim field,
index or -1)."""


def drone_settings(found: dict[str, float | None], cfg: Config
                   ) -> dict[tuple[str, str], tuple[Any, str]]:  # fmt: skip
    """``sim`` settings from the drone's own parameters where they differ from the configured
    ones: {(section, key): (value, note)}."""
    from magnasketch.flight.preflight import ASSUMED_GAINS

    out: dict[tuple[str, str], tuple[Any, str]] = {}
    values: dict[str, Any] = {}
    for name, (attr, i) in {**ASSUMED_GAINS, **READ_PARAMS}.items():
        have = found.get(name)
        if have is None or not math.isfinite(have):
            continue
        cur = values.get(attr, getattr(cfg.sim, attr))
        want = float(cur[i] if i >= 0 else cur)
        if attr == "mel_mass_thrust" and want == 0:
            continue
        if math.isclose(have, want, rel_tol=1e-3, abs_tol=1e-6):
            continue
        if i >= 0:
            seq = list(cur)
            seq[i] = float(have)
            values[attr] = tuple(seq)
        else:
            values[attr] = float(have)
        prev = out.get(("sim", attr), (None, ""))[1]
        note = f"{prev}, {name}" if prev else f"read from the drone: {name}"
        out["sim", attr] = (list(values[attr]) if i >= 0 else values[attr], note)
    return out
