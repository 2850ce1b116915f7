"""Shared test fixtures: the paper's released data lives in ../shared/data/paper beside the repo."""

from __future__ import annotations

import json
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


# --- distribution over xdist workers (``-n 2 --dist loadgroup``, see docs/performance.md) ---------

CHEAP_SHARED = frozenset({"paper_dir", "chromium_exe"})
"""Module/session fixtures that cost nothing to repeat on another worker: they do not group."""

DURATIONS = json.loads((Path(__file__).parent / "durations.json").read_text())
"""Seconds of the slowest tests (setup + call, from ``pytest --durations=60 -n 2``, a loaded
machine; 1 s for any other): the slowest work units are handed out first so that no worker is left
with a long one at the end. Only the order depends on these numbers, never what runs."""


def _cost(nodeid: str) -> float:
    return float(DURATIONS.get(nodeid, 1.0))


def _shared_fixtures(item: pytest.Item) -> list[str]:
    """The module- and session-scoped fixtures ``item`` uses (directly or not), by definition."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return []
    found = []
    for name in info.names_closure:
        for fd in info.name2fixturedefs.get(name, ()):
            if fd.scope in ("module", "session") and fd.baseid and name not in CHEAP_SHARED:
                found.append(f"{fd.baseid}::{name}")
    return found


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Group tests that share an expensive fixture onto one worker (``xdist_group``: tests with
    a common module/session fixture, transitively), so that each such fixture is built once;
    every other test is its own work unit. Then order the units slowest first (their tests keep
    their relative order), which is what ``--dist loadgroup --no-loadscope-reorder`` hands out."""
    parent: dict[str, str] = {}

    def find(a: str) -> str:
        while parent.setdefault(a, a) != a:
            a = parent[a]
        return a

    shared = [_shared_fixtures(it) for it in items]
    for fx in shared:
        for other in fx[1:]:
            parent[find(other)] = find(fx[0])
    units: dict[str, list[pytest.Item]] = {}
    for it, fx in zip(items, shared, strict=True):
        if fx:
            group = find(fx[0]).replace("/", ".").replace(":", ".")
            it.add_marker(pytest.mark.xdist_group(group))
            units.setdefault(group, []).append(it)
        else:
            units.setdefault(it.nodeid, []).append(it)
    order = sorted(units.values(), key=lambda u: -sum(_cost(it.nodeid) for it in u))
    items[:] = [it for unit in order for it in unit]
