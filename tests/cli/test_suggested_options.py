"""Every option a drawing-stage note or error suggests exists on each command that prints them."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
import typer

from magnasketch.cli import app, main

DRAWING = Path(__file__).resolve().parents[2] / "src" / "magnasketch" / "drawing"
_OPTION = re.compile(r"(?<![\w-])--[a-z][a-z-]+")


def suggested_options() -> set[str]:
    """Options named inside string literals of the drawing package (its notes and errors)."""
    found: set[str] = set()
    for f in DRAWING.glob("*.py"):
        for line in f.read_text().splitlines():
            quote = min((i for i in (line.find('"'), line.find("'")) if i >= 0), default=-1)
            if quote >= 0 and not line.lstrip().startswith("#"):
                found |= set(_OPTION.findall(line[quote:]))
    return found


def options_of(name: str) -> set[str]:
    cmd = typer.main.get_command(app).commands[name]  # type: ignore[attr-defined]
    return {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)}


def test_the_drawing_package_suggests_options() -> None:
    assert {"--board", "--fit", "--font", "--margin", "--text-mode"} <= suggested_options()


@pytest.mark.parametrize("command", ["strokes", "plan", "draw"])
def test_each_suggested_option_exists(command: str) -> None:
    missing = suggested_options() - options_of(command)
    assert not missing, f"{command} lacks {sorted(missing)}"


def test_draw_refuses_a_bad_drawing_option_before_any_work(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(sys, "argv", ["magnasketch", "draw", "text:Hi", "-o", str(tmp_path / "r"),
                                      "--fit", "cover"])  # fmt: skip
    with pytest.raises(SystemExit) as e:
        main()
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.startswith("error: fit must be") and err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_drawing_options_reach_the_configuration() -> None:
    from magnasketch.cli.drawing_opts import drawing_overrides, with_drawing_options
    from magnasketch.config import load_config

    cfg = with_drawing_options(
        load_config(),
        drawing_overrides(
            board="500x400mm",
            margin="5mm",
            fit="none",
            rotate=90.0,
            start="-0.1,0.1",
            font="scripts",
            text_mode="skeleton",
        ),
    )
    assert (cfg.board.width_m, cfg.board.height_m, cfg.board.margin_m) == pytest.approx(
        (0.5, 0.4, 0.005)
    )
    d = cfg.drawing
    assert (d.fit, d.rotate_deg, d.start_xy_m, d.text_font, d.text_mode) == (
        "none", 90.0, (-0.1, 0.1), "scripts", "skeleton"
    )  # fmt: skip
