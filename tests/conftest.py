"""Shared test fixtures: the paper's released data lives in ../shared/data/paper beside the repo."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO.parent / "shared" / "data" / "paper"


@pytest.fixture(scope="session")
def paper_dir() -> Path:
    """Folder of the paper's data (waypoints/, mpc_outputs/, flight_logs/, images/, mesh/)."""
    if not PAPER.is_dir():
        pytest.skip(f"paper data not found at {PAPER}")
    return PAPER
