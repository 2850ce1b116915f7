"""Options shared by many commands."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.config import Config, load_config

PresetOpt = typer.Option(
    None, "--preset", "-p", help="Parameter preset: cf21 (default), cf21-free, paper, paper-free."
)
ConfigOpt = typer.Option(
    None, "--config", "-c", help="TOML file overriding any setting (see 'config show')."
)


def get_config(preset: str | None, config: Path | None) -> Config:
    """Load the configuration and print its warnings (e.g. the paper's impossible magnet) to stderr."""
    cfg = load_config(preset, config)
    for w in cfg.warnings:
        typer.secho(f"warning: {w}", fg="yellow", err=True)
    return cfg
