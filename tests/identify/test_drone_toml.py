"""The combined drone through ``identify()`` as the command runs it: the TOML it writes keeps the
board settings it was given, holds the identified values, and ``draw -c drone.toml`` (its
configuration loader) builds a simulator that flies the identified drone."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from conftest import POLY, hidden_vehicle
from test_recovery import check

from magnasketch.board import BoardPose
from magnasketch.cli.options import get_config
from magnasketch.config import load_config
from magnasketch.firmware.power import hover_pwm
from magnasketch.flight.simbackend import SimBackend, make_vehicle
from magnasketch.identify.run import identify
from magnasketch.model.params import GRAV, MASS


@pytest.fixture(scope="module")
def combined(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object, object, list[str]]:
    tmp = tmp_path_factory.mktemp("combined")
    board = tmp / "board.toml"
    board.write_text("[flight]\nboard_grid = 4\nmax_speed_mps = 0.8\n")
    hidden, vehicle = hidden_vehicle("combined", "mellinger")
    out, said = tmp / "drone.toml", []
    ident = identify(SimBackend(vehicle, BoardPose()), load_config(None, board), out,
                     tmp / "drone-identify", controller="mellinger",
                     mass_kg=hidden.model.mass_kg, base_toml=board, echo=said.append)  # fmt: skip
    return out, ident, hidden, said


def test_the_combined_drone_is_recovered(combined) -> None:  # noqa: ANN001
    _, ident, hidden, said = combined
    check(ident.estimates(), {"thrust_scale": 0.92, "estimate_delay_s": 0.02, "motor_tau_s": 0.03,
                              "friction_mu": 0.16}, "mellinger")  # fmt: skip
    assert any(line.startswith("thrust scale 0.91") for line in said)  # 0.9199 +- 0.0001
    assert any("friction coefficient" in line for line in said)


def test_the_toml_holds_the_drone_and_the_board(combined) -> None:  # noqa: ANN001
    out, ident, hidden, _ = combined
    cfg = load_config(None, out)
    assert cfg.preset == "cf21"
    assert cfg.flight.board_grid == 4 and cfg.flight.max_speed_mps == 0.8  # from board.toml
    est = ident.estimates()
    scale = est["thrust_scale"].value
    assert cfg.sim.motor_thrust_poly_N == pytest.approx([c * scale for c in POLY], rel=1e-6)
    assert cfg.model.mass_kg == pytest.approx(hidden.model.mass_kg, rel=1e-6)  # the weighed mass
    assert cfg.sim.motor_tau_s == pytest.approx(est["motor_tau_s"].value, abs=1e-4)
    assert cfg.sim.estimate_delay_s == pytest.approx(est["estimate_delay_s"].value, abs=1e-4)
    assert cfg.model.friction_mu == pytest.approx(est["friction_mu"].value, rel=1e-6)
    assert cfg.model.arm_k_vertical_Npm == pytest.approx(est["arm_k_vertical_Npm"].value, rel=1e-6)
    # weaker propellers: the Mellinger is told more PWM per newton, the PID a higher base
    assert cfg.flight.mellinger_mass_thrust == pytest.approx(132000 / 0.92, rel=0.03)
    assert cfg.flight.thrust_base_pwm > cfg.sim.thrust_base_pwm
    report = json.loads((out.parent / "drone-identify" / "identify.json").read_text())
    assert set(report["estimates"]) >= {"thrust_scale", "friction_mu", "estimate_delay_s"}
    assert all(math.isfinite(v["se"]) for v in report["estimates"].values())
    text = out.read_text()
    assert "# thrust scale fitted 0.91" in text  # each key says what it was fitted as


def test_draw_builds_the_identified_drone_from_the_toml(combined) -> None:  # noqa: ANN001
    out, _, hidden, _ = combined
    cfg = get_config(None, out)  # what draw -c drone.toml loads
    truth = make_vehicle(hidden, controller="mellinger")
    learned = make_vehicle(cfg, controller="mellinger")  # the drone draw's learning flies
    nominal = make_vehicle(load_config("cf21"), controller="mellinger")
    assert learned.plant[MASS] == pytest.approx(truth.plant[MASS], rel=1e-6)
    assert learned.motor_curve[1:4] == pytest.approx(truth.motor_curve[1:4], rel=0.01)
    assert nominal.motor_curve[1] == pytest.approx(POLY[0])

    def hover(v) -> float:  # noqa: ANN001 - PWM per motor that carries the drone
        return hover_pwm(v.cfg.sim, v.model.kt_N, float(v.plant[MASS] * v.plant[GRAV]))

    assert hover(learned) == pytest.approx(hover(truth), rel=0.002)
    assert hover(nominal) < 0.9 * hover(truth)  # cf21's simulator would have hovered 12 % lower
    assert cfg.sim.motor_tau_s == pytest.approx(0.03, abs=0.004)
    assert cfg.model.friction_mu == pytest.approx(0.16, rel=0.12)


def test_a_flight_that_lands_early_fits_nothing_and_writes_nothing(tmp_path: Path) -> None:
    from magnasketch.identify.run import FlightEnded

    # a battery that sags below flight.min_battery_V (3.4 V) some 10 s into the manoeuvre
    hidden = load_config("cf21", overrides={"sim": {"battery_sag_Vps": 0.04}})
    vehicle = make_vehicle(hidden, controller="pid", noise=hidden.sim.noise)
    out = tmp_path / "drone.toml"
    with pytest.raises(FlightEnded, match=r"aborted \(battery low .*\); landed; nothing fitted"):
        identify(SimBackend(vehicle, BoardPose()), load_config("cf21"), out, tmp_path / "run",
                 controller="pid", echo=lambda m: None)  # fmt: skip
    assert not out.exists()
    assert (tmp_path / "run" / "log.csv").stat().st_size > 10_000
    assert not vehicle.motors().any() and not vehicle.crashed  # on the ground, motors stopped
