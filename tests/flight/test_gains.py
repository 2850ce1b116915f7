"""The Mellinger xy and roll/pitch gains the flight writes (``flight.mellinger_xy_gains``,
``mellinger_att_gains``): which parameters, when, and what they do to a hovering drone."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from magnasketch.config import load_config, override
from magnasketch.errors import UserError
from magnasketch.flight.preflight import ParamPlan
from magnasketch.sim.vehicle import VirtualCrazyflie

NO_GAINS = {"mellinger_xy_gains": [], "mellinger_att_gains": []}
STIFF = {"mellinger_xy_gains": [2.0, 0.45, 1.0, 0.02], "mellinger_att_gains": [140000.0, 20000.0]}
"""The gains docs/disturbance.md measured (the default writes none)."""


def test_the_gains_are_written_for_our_mellinger_flights_only() -> None:
    assert set(ParamPlan.for_flight(load_config(), "mellinger").writes) == {
        "stabilizer.controller", "ctrlMel.mass"}  # the default: the drone's own gains
    cfg = override(load_config(), {"flight": STIFF})
    mel = ParamPlan.for_flight(cfg, "mellinger").writes
    assert mel["ctrlMel.kp_xy"] == cfg.flight.mellinger_xy_gains[0]
    assert mel["ctrlMel.i_range_xy"] == cfg.flight.mellinger_xy_gains[3]
    assert mel["ctrlMel.kR_xy"] == cfg.flight.mellinger_att_gains[0]
    assert not any(n.startswith("ctrlMel.k") for n in ParamPlan.for_flight(cfg, "pid").writes)
    paper = ParamPlan.for_flight(cfg, "mellinger", tuned=False).writes
    assert "ctrlMel.mass" in paper and "ctrlMel.kp_xy" not in paper
    none = ParamPlan.for_flight(override(cfg, {"flight": NO_GAINS}), "mellinger").writes
    assert set(none) == {"stabilizer.controller", "ctrlMel.mass"}


@pytest.mark.parametrize("gains", [[2.0, 0.45, 1.0], [2.0, 0.45, 1.0, -0.1], [50, 0.45, 1, 0.02]])
def test_gains_of_the_wrong_length_or_out_of_range_are_refused(gains: list[float]) -> None:
    with pytest.raises(UserError, match="mellinger_xy_gains"):
        override(load_config(), {"flight": {"mellinger_xy_gains": gains}})


def _hover(flight: dict, att_deg: float, tau_s: float, *, step_m: float = 0.0, scale: float = 1.0,
           seconds: float = 6.0, noise: str = "lighthouse") -> tuple[np.ndarray, VirtualCrazyflie]:  # fmt: skip
    """Estimated x, y (n, 2) of a Mellinger drone hovering at 0.3 m with the parameters the
    flight writes (the xy gains times ``scale``), ``step_m`` along x after take-off."""
    base = override(load_config(), {"flight": {**STIFF, **flight}})
    cfg = dataclasses.replace(base, sim=dataclasses.replace(
        base.sim, attitude_error_deg=att_deg, attitude_error_tau_s=tau_s, lighthouse_jitter_m=0.0,
        velocity_noise_mps=0.0, gyro_noise_radps=0.0, lighthouse_field_m=0.0,
        lighthouse_bias_m=0.0))  # fmt: skip
    cf = VirtualCrazyflie(cfg, controller="mellinger", noise=noise, seed=3)
    for name, value in ParamPlan.for_flight(cfg, "mellinger").writes.items():
        k = scale if name.endswith(("kp_xy", "kd_xy", "ki_xy")) else 1.0
        cf.set_param(name, value * k)
    cf.hl_takeoff(0.3, 2.0)
    cf.advance(3.0)
    x0 = cf.estimator.pos[:2].copy()
    out = []
    for _ in range(int(seconds / 0.01)):
        cf.setpoint_full_state(np.array([x0[0] + step_m, x0[1], 0.3]), np.zeros(3), np.zeros(3),
                               np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3))  # fmt: skip
        cf.advance(0.01)
        out.append(cf.estimator.pos[:2] - x0)
    return np.array(out), cf


def test_the_written_gains_hold_a_tilted_drone_closer_to_its_setpoint() -> None:
    """A constant 0.5 deg tilt error: the stock gains (kp 0.4 N/m) leave the drone ~7 mm off
    (m g tilt / kp, the integral 0.05 N/(m s) slow); the written ones take it out."""
    off = {}
    for name, flight in (("stock", NO_GAINS), ("written", {})):
        xy, cf = _hover(flight, 0.5, 1e6)
        err = cf.estimator.attitude_error
        assert math.degrees(np.abs(err).max()) > 0.2  # this seed draws a real tilt
        off[name] = float(np.linalg.norm(xy[-100:].mean(axis=0)))
    assert off["stock"] > 2e-3
    assert off["written"] < 0.2 * off["stock"]


@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_the_written_gains_settle_a_free_flight_step_even_doubled(scale: float) -> None:
    """Stability margin in free flight: a 2 cm step settles (overshoot < 30 %, no oscillation in
    the last second) with the written gains and with their xy gains doubled."""
    xy, _ = _hover({}, 0.0, 1.5, step_m=0.02, scale=scale, seconds=4.0, noise="none")
    x = xy[:, 0]
    assert x.max() < 0.02 * 1.3
    assert abs(x[-100:].mean() - 0.02) < 1e-3
    assert np.ptp(x[-100:]) < 1e-3


def test_the_stock_roll_pitch_gains_do_not_carry_the_written_xy_gains() -> None:
    """Why mellinger_att_gains: with the firmware's kR_xy the roll/pitch loop lags so much that
    the written xy gains, doubled, oscillate (the test above shows they do not with ours)."""
    xy, _ = _hover({"mellinger_att_gains": []}, 0.0, 1.5, step_m=0.02, scale=2.0, seconds=4.0,
                   noise="none")  # fmt: skip
    assert np.ptp(xy[-100:, 0]) > 3e-3
