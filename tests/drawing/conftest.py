"""Fixtures for the drawing tests: the headless chromium of the results tests."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def chromium_exe() -> str:
    """Path of Debian's chromium, installed when missing (see tests/results/conftest.py)."""
    from results.conftest import _find, _install

    exe = _find()
    if exe is None:
        why = _install()
        exe = _find()
        if exe is None:
            pytest.skip(f"chromium unavailable and could not be installed: {why}")
    return exe
