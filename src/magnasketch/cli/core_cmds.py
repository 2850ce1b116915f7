"""Foundation commands: config show, model check, optimize, bench mpc."""

from __future__ import annotations

from pathlib import Path

from magnasketch.cli.app import config_app
from magnasketch.cli.options import ConfigOpt, PresetOpt, get_config


@config_app.command("show")
def config_show(
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Print every parameter with its value, unit and meaning."""
    from rich.console import Console
    from rich.table import Table

    from magnasketch.config import iter_fields

    cfg = get_config(preset, config)
    table = Table(title=f"magnasketch configuration (preset {cfg.preset})")
    for col in ("setting", "value", "unit", "meaning"):
        table.add_column(col)
    for sec, name, value, unit, doc in iter_fields(cfg):
        table.add_row(f"{sec}.{name}", _fmt(value), unit, doc)
    Console().print(table)


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, tuple):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return str(v)
