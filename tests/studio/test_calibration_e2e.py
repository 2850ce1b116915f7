"""Board calibration step by step in the page, against a sim-server: each point calibrate-board
asks for becomes a step, *Measured* is its Enter. The virtual drone cannot be carried, so the fit
refuses the four identical points, and the page says so in one line."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from results.cdp import Browser

from magnasketch.studio.inputs import settings_toml

from .browser import click, open_page, shot, text
from .conftest import Running


@pytest.fixture(scope="module")
def page(chromium_exe: str, studio: Running) -> Iterator[Browser]:
    b = Browser(chromium_exe, width=1280, height=1000)
    try:
        for domain in ("Runtime", "Log", "Page"):
            b.call(f"{domain}.enable")
        open_page(b, f"{studio.base}/?token={studio.token}")
        yield b
    finally:
        b.close()


def test_calibration_steps_through_each_point(page: Browser, studio: Running,
                                              sim_server: Running) -> None:  # fmt: skip
    page.evaluate(f"document.getElementById('uri').value = '{sim_server.base}'")
    page.evaluate("document.getElementById('grid').value = '2'")
    click(page, "calib-start")
    for step, corner in enumerate(("bottom-left", "bottom-right", "top-right", "top-left"), 1):
        page.wait_for(f"S.calib && S.calib.step === {step} && "
                      "!document.getElementById('calib-next').disabled", 60)  # fmt: skip
        assert text(page, "calib-prompt").startswith(f"{step}/4: ")
        assert corner in text(page, "calib-prompt")
        if step == 2:
            shot(page, "08-calibration", "step-board")
        click(page, "calib-next")
    page.wait_for("S.calib.finished === true", 60)
    msg = text(page, "calib-prompt")
    assert "too close together" in msg and "\n" not in msg  # calibrate-board's own one line
    assert text(page, "calib-log").count(" m") >= 4  # each point's averaged estimate
    assert not (studio.work / "board.toml").exists()


def test_a_measured_board_goes_into_every_new_drawings_settings(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text('[flight]\ncontroller = "pid"\n\n[sim]\nnoise = "none"\n')
    board = tmp_path / "board.toml"
    board.write_text("[flight]\nboard_origin_m = [0.1, 0.2, 0.03]\nboard_yaw_rad = 0.5\n")
    text_ = settings_toml(base, {"planning": {"speed_mps": 0.1}}, board)
    (tmp_path / "s.toml").write_text(text_)
    from magnasketch.config import load_config

    cfg = load_config(None, tmp_path / "s.toml")
    assert cfg.flight.board_origin_m == (0.1, 0.2, 0.03) and cfg.flight.board_yaw_rad == 0.5
    assert cfg.flight.controller == "pid" and cfg.sim.noise == "none"
    assert cfg.planning.speed_mps == 0.1
