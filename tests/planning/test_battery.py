"""The battery model: the simulator's cell, the flight's threshold and the 250 mAh Crazyflie 2.1."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.errors import UserError
from magnasketch.planning.battery import BatteryModel


def test_default_cell_is_a_250_mAh_crazyflie_with_the_stylus() -> None:
    cfg = load_config("cf21")
    b = BatteryModel.from_config(cfg)
    # Bitcraze's 7 min bare (27 g), scaled by mass^1.5 to the 33.9 g drone with its stylus
    assert b.physical_flight_s == pytest.approx(420 * (0.027 / cfg.model.mass_kg) ** 1.5)
    assert 4.5 * 60 < b.time_to_low_s < 5.5 * 60
    assert b.time_to_low_s == pytest.approx(b.physical_flight_s, rel=0.05)
    assert b.budget_s == pytest.approx(0.8 * b.time_to_low_s)
    assert b.capacity_J == pytest.approx(0.250 * 3600 * 3.7)
    assert b.energy_J(b.physical_flight_s) == pytest.approx(b.capacity_J, rel=1e-9)


def test_the_simulated_drone_reaches_the_threshold_when_predicted() -> None:
    from magnasketch.flight.simbackend import make_vehicle

    cfg = load_config("cf21")
    b = BatteryModel.from_config(cfg)
    v = make_vehicle(cfg, seed=0, noise="none")
    v.pwm[:] = b.load * 65535.0
    v._motor_on_s = b.time_to_low_s  # noqa: SLF001 - the motor time the battery has run
    assert v.vbat == pytest.approx(cfg.flight.min_battery_V, abs=1e-9)
    v._motor_on_s = 0.9 * b.time_to_low_s  # noqa: SLF001
    assert v.vbat > cfg.flight.min_battery_V
    assert b.voltage(b.time_to_low_s) == pytest.approx(cfg.flight.min_battery_V)


def test_swap_gives_a_full_battery_on_the_ground_only() -> None:
    from magnasketch.flight.simbackend import make_vehicle

    cfg = load_config("cf21")
    v = make_vehicle(cfg, seed=0, noise="none")
    v._motor_on_s = 200.0  # noqa: SLF001
    low = v.vbat
    v.swap_battery()
    assert v.vbat == pytest.approx(cfg.sim.battery_full_V) and v.vbat > low + 0.3
    v.pwm[:] = 30000.0
    with pytest.raises(RuntimeError):
        v.swap_battery()


def test_heavier_drone_flies_shorter_and_drains_faster() -> None:
    cfg = load_config("cf21")
    heavy = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, payload_mass_kg=0.010))
    a, b = BatteryModel.from_config(cfg), BatteryModel.from_config(heavy)
    assert b.physical_flight_s < a.physical_flight_s and b.power_W > a.power_W
    assert b.load > a.load and b.time_to_low_s < a.time_to_low_s  # a larger drop under load


@pytest.mark.parametrize("key,value", [("reserve", 0.95), ("reserve", -0.1), ("max_parts", 0),
                                       ("capacity_mAh", 0.0)])  # fmt: skip
def test_bad_battery_settings_are_one_line(key: str, value: float) -> None:
    cfg = load_config("cf21", overrides={"battery": {key: value}})
    with pytest.raises(UserError, match="battery"):
        BatteryModel.from_config(cfg)


def test_config_show_lists_the_battery_section() -> None:
    from magnasketch.config import iter_fields

    names = {(s, n) for s, n, *_ in iter_fields(load_config("cf21"))}
    assert {("battery", "reserve"), ("battery", "max_parts"), ("battery", "parking_xy_m")} <= names
    assert np.isfinite(BatteryModel.from_config(load_config("paper")).time_to_low_s)


def test_pwm_ratio_is_the_simulators_motor_curve() -> None:
    from magnasketch.firmware.power import hover_pwm
    from magnasketch.planning.battery import pwm_ratio

    for preset in ("cf21", "paper"):
        cfg = load_config(preset)
        for thrust in (0.2, 0.33, 0.5):
            assert pwm_ratio(cfg.sim, cfg.model.kt_N, thrust) == pytest.approx(
                hover_pwm(cfg.sim, cfg.model.kt_N, thrust) / 65535.0, rel=1e-12
            )
