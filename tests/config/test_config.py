"""Presets, TOML overrides and their errors."""

from __future__ import annotations

import math

import pytest

from magnasketch.config import iter_fields, load_config, preset
from magnasketch.errors import UserError


def test_paper_preset_is_the_papers_table() -> None:
    m = load_config("paper").model
    assert m.mass_kg == pytest.approx(0.033885)
    assert m.kt_N == pytest.approx(0.1471, rel=1e-3)
    assert m.km_Nm == pytest.approx(1.18e-4, rel=1e-2)
    assert m.airframe_inertia_kgm2 == (1.66e-5, 1.66e-5, 2.93e-5)
    assert m.arm_length_m == pytest.approx(0.046 / math.sqrt(2))
    assert m.gravity_mps2 == 9.8
    assert m.contact == "paper" and m.paper_magnet_force_N == 2.0 and m.friction_mu == 0.08
    assert (m.u_min, m.u_max) == (-1.686, 5.6)
    assert any("beyond what a Crazyflie can produce" in w for w in load_config("paper").warnings)


def test_cf21_default_uses_firmware_torque_ratio_and_unit_bounds() -> None:
    cfg = load_config()
    assert cfg.preset == "cf21"
    m = cfg.model
    assert m.km_Nm / m.kt_N == pytest.approx(0.006)
    assert (m.u_min, m.u_max) == (0.0, 1.0)
    assert m.contact == "compliant"
    assert cfg.warnings == []
    assert preset("cf21-free").model.contact == "none"
    assert preset("paper-free").model.contact == "none"


def test_every_field_has_unit_or_doc() -> None:
    for sec, name, _value, _unit, doc in iter_fields(load_config()):
        assert doc, f"{sec}.{name} has no description"


def test_toml_overrides_and_preset_from_file(tmp_path) -> None:
    f = tmp_path / "c.toml"
    f.write_text('preset = "paper"\n[model]\nmagnet_pull_N = 0.05\n[mpc]\nhorizon = 30\n')
    cfg = load_config(toml_path=f)
    assert cfg.preset == "paper" and cfg.model.magnet_pull_N == 0.05 and cfg.mpc.horizon == 30
    assert load_config("cf21", f).preset == "cf21"  # the command line wins over the file


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[model]\nmagnet_pull_N = 'lots'\n", "must be a number"),
        ("[model]\nnot_a_field = 1\n", "unknown setting model.not_a_field"),
        ("[nope]\nx = 1\n", "unknown section [nope]"),
        ("[mpc]\nhorizon = 1.5\n", "whole number"),
        ("[mpc]\nhorizon = 1\n", "between 2 and 500"),
        ("[model]\nairframe_mass_kg = -1.0\n", "must be positive"),
        ("[model]\npayload_com_m = [0.0, 1.0]\n", "list of 3"),
        ("[model]\nmagnet_pull_N = nan\n", "finite"),
        ("this is = not toml [", "not valid TOML"),
        ('preset = "nope"\n', "unknown preset"),
        (
            "[flight]\nboard_map_x_m = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
            "6 \\(quadratic\\) or 10",
        ),
        (
            "[flight]\nboard_map_x_m = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
            "all have",
        ),
        ('[sim]\nboard_calibration = "twice"\n', "grid, origin, none"),
    ],
)
def test_bad_toml_is_a_user_error(tmp_path, text: str, message: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(UserError, match=message.replace("[", r"\[")):
        load_config(toml_path=f)


def test_board_maps_of_either_order_and_the_old_calibration_flag_load(tmp_path) -> None:
    f = tmp_path / "old.toml"
    six, ten = [0.001] + [0.0] * 5, [0.001] + [0.0] * 8 + [0.5]
    f.write_text(f"[flight]\nboard_map_x_m = {six}\n[sim]\nboard_calibrated = false\n")
    cfg = load_config(toml_path=f)  # a 6-term map and the old flag, from before the cubic map
    assert cfg.flight.board_map_x_m == tuple(six) and cfg.sim.board_calibration == "none"
    f.write_text("[flight]\n" + "".join(f"board_map_{a}_m = {ten}\n" for a in "xyz"))
    assert load_config(toml_path=f).flight.board_map_z_m == tuple(ten)


def test_missing_config_file(tmp_path) -> None:
    with pytest.raises(UserError, match="not found"):
        load_config(toml_path=tmp_path / "absent.toml")


def test_the_paper_sequence_settings_of_old_files_load_in_the_paper_section(tmp_path) -> None:
    f = tmp_path / "old.toml"
    f.write_text("[sim]\nseq_hold_height_m = 0.018\nhl_speed_mps = 0.05\ncontroller = 'mellinger'\n"
                 "noise = 'none'\n")  # fmt: skip
    cfg = load_config(toml_path=f)
    assert cfg.paper.hold_height_m == 0.018
    assert cfg.paper.waypoint_speed_mps == 0.05
    assert cfg.paper.controller == "mellinger"
    assert cfg.sim.noise == "none"
    f.write_text("[paper]\ncontroller = 'lqr'\n")
    with pytest.raises(UserError, match="paper.controller"):
        load_config(toml_path=f)


def test_a_paper_setting_given_under_its_old_and_new_name_is_refused(tmp_path) -> None:
    f = tmp_path / "both.toml"
    f.write_text("[sim]\nseq_hold_s = 1.0\n[paper]\nhold_s = 2.0\n")
    with pytest.raises(UserError, match="paper.hold_s is set twice .*sim.seq_hold_s"):
        load_config(toml_path=f)
