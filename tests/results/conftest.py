"""Fixtures for the results tests: a headless chromium, installed from Debian when missing."""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
from pathlib import Path

import pytest

LOCK = Path("/tmp/magnasketch-chromium-install.lock")


def _find() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _install() -> str:
    """apt-get install chromium (as root, once across test workers); returns what went wrong."""
    if not shutil.which("apt-get"):
        return "apt-get is not available"
    if os.geteuid() != 0:
        return "not root, cannot apt-get install chromium (install it: apt-get install chromium)"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    with open(LOCK, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # the other xdist worker may be installing it
        if _find():
            return ""
        for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "chromium"]):
            try:
                r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
            except subprocess.TimeoutExpired:
                return f"{' '.join(cmd)} timed out"
            if r.returncode != 0:
                return f"{' '.join(cmd)} failed: {(r.stderr or r.stdout).strip()[-300:]}"
    return ""


@pytest.fixture(scope="session")
def chromium_exe() -> str:
    """Path of Debian's chromium, installing it when missing; skips only if that is impossible."""
    exe = _find()
    if exe is None:
        why = _install()
        exe = _find()
        if exe is None:
            pytest.skip(f"chromium unavailable and could not be installed: {why}")
    return exe
