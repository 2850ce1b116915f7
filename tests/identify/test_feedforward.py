"""The thrust feed-forward identify writes: a drone with other propellers, told the corrected
``ctrlMel.massThrust``, presses on the board as the model does instead of floating above it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from magnasketch.config import load_config, override
from magnasketch.flight.preflight import ParamPlan
from magnasketch.flight.sequence import FlightSequence
from magnasketch.flight.simbackend import SimBackend, make_vehicle
from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.identify.feedforward import feed_forward_keys, matched_pwm

CFG = load_config("cf21")
POLY = tuple(CFG.sim.motor_thrust_poly_N)


def _poly(r: float, poly: tuple[float, ...], s: float = 1.0) -> float:
    a, b, c = poly
    return s * (a * r * r + b * r + c)


@pytest.mark.parametrize("scale", [0.9, 0.95, 1.1])
def test_the_corrected_scale_gives_the_models_force_at_hover(scale: float) -> None:
    m = CFG.model.mass_kg
    keys = feed_forward_keys(scale, CFG, m, {})
    m1 = keys["mellinger_mass_thrust"][0]
    pwm0, pwm1 = CFG.sim.mel_mass_thrust * m * 9.81, m1 * m * 9.81
    assert _poly(pwm1 / 65535, POLY, scale) == pytest.approx(_poly(pwm0 / 65535, POLY), rel=1e-5)
    assert (m1 > CFG.sim.mel_mass_thrust) == (scale < 1)  # weaker propellers: more PWM per newton
    t1 = keys["thrust_base_pwm"][0]
    assert _poly(t1 / 65535, POLY, scale) == pytest.approx(
        _poly(CFG.sim.thrust_base_pwm / 65535, POLY), rel=1e-3)  # fmt: skip
    assert matched_pwm(40000.0, 1.0, POLY) == pytest.approx(40000.0)


def test_nothing_is_written_for_the_configured_thrust_or_a_linear_motor() -> None:
    assert feed_forward_keys(1.002, CFG, CFG.model.mass_kg, {}) == {}
    linear = override(CFG, {"sim": {"motor_model": "linear"}})
    assert feed_forward_keys(1.1, linear, CFG.model.mass_kg, {}) == {}


def test_the_drones_own_mass_thrust_is_the_one_corrected() -> None:
    keys = feed_forward_keys(1.1, CFG, CFG.model.mass_kg, {"ctrlMel.massThrust": 120000.0})
    assert keys["mellinger_mass_thrust"][0] < 120000.0
    assert "120000" in keys["mellinger_mass_thrust"][1]


def test_the_flight_writes_it_before_a_mellinger_flight_only() -> None:
    cfg = override(CFG, {"flight": {"mellinger_mass_thrust": 125000.0}})
    assert ParamPlan.for_flight(cfg, "mellinger").writes["ctrlMel.massThrust"] == 125000.0
    assert "ctrlMel.massThrust" not in ParamPlan.for_flight(cfg, "pid").writes
    assert "ctrlMel.massThrust" not in ParamPlan.for_flight(CFG, "mellinger").writes


def _pressed(tmp_path: Path, drone_cfg, flight_cfg, tag: str) -> tuple[float, float]:  # noqa: ANN001
    """Fly a 3 s pen-down line pressed 5 mm into the board on ``drone_cfg``'s drone with
    ``flight_cfg``'s settings; (share of the drawing with ink, mean true body z in m)."""
    from helpers import fast_config  # tests/flight

    t = np.arange(0.0, 3.0 + 1e-9, 0.01)
    n = len(t)
    pos = np.column_stack([0.03 * np.sin(2 * np.pi * t / 3), np.zeros(n), np.full(n, -0.005)])
    from magnasketch.trajectory import Trajectory

    x = np.column_stack([pos, np.tile([1.0, 0, 0, 0], (n, 1)), np.zeros((n, 6))])
    x[:, 7] = 0.03 * 2 * np.pi / 3 * np.cos(2 * np.pi * t / 3)
    traj = Trajectory(t=t, x=x, acc=np.zeros((n, 3)), u=np.full((n, 4), 0.5))
    cfg = override(fast_config(), {"flight": {"mellinger_mass_thrust":
                                              flight_cfg.flight.mellinger_mass_thrust}})  # fmt: skip
    v = make_vehicle(drone_cfg, seed=1, controller="mellinger", noise="none")
    r = FlightSequence(SimBackend(v), traj, cfg, tmp_path / f"{tag}.csv",
                       controller="mellinger").run()  # fmt: skip
    assert r.status == "landed", r.reason
    log = read_flight_log(tmp_path / f"{tag}.csv")
    d = log.col("mode") == MODES.index("draw")
    return float(log.col("ink")[d].mean()), float(log.col("true_z")[d].mean())


def test_a_drone_with_stronger_propellers_draws_once_its_feed_forward_is_corrected(
    tmp_path: Path,
) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "flight"))
    strong = override(CFG, {"sim": {"motor_thrust_poly_N": [c * 1.1 for c in POLY]}})
    fixed = override(CFG, {"flight": {
        "mellinger_mass_thrust": feed_forward_keys(1.1, CFG, CFG.model.mass_kg, {})[
            "mellinger_mass_thrust"][0]}})  # fmt: skip
    ink_nominal, _ = _pressed(tmp_path, CFG, CFG, "nominal")
    ink_strong, z_strong = _pressed(tmp_path, strong, CFG, "strong")
    ink_fixed, z_fixed = _pressed(tmp_path, strong, fixed, "fixed")
    assert ink_nominal > 0.95
    assert ink_strong < 0.5  # the Mellinger's z integral cannot take out 10 % of the weight
    assert ink_fixed > 0.95
    assert z_strong > z_fixed + 0.004
