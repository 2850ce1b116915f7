"""Shared test fixtures: the paper's released data lives in ../shared/data/paper beside the repo."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# the test doubles (the kinematic stand-in), importable from every test folder
sys.path.insert(0, str(Path(__file__).resolve().parent / "doubles"))

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO.parent / "shared" / "data" / "paper"


@pytest.fixture(scope="session")
def paper_dir() -> Path:
    """Folder of the paper's data (waypoints/, mpc_outputs/, flight_logs/, images/, mesh/)."""
    if not PAPER.is_dir():
        pytest.skip(f"paper data not found at {PAPER}")
    return PAPER
