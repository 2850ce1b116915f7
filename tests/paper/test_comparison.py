"""The comparison flies each method as its authors flew it, and says so."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import magnasketch.paper.fly as paper_fly
from magnasketch.config import load_config
from magnasketch.paper.comparison import Prepared, fly_method
from magnasketch.paper.comparison_report import firmware


@pytest.mark.parametrize("method", ["hl", "mpc-free", "mpc-magnet"])
def test_the_papers_methods_fly_on_the_firmware_the_paper_flew(
    method: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen = {}

    def record(cfg, flown, run_dir, **kw):  # noqa: ANN001, ANN003, ANN202
        seen["reset"] = cfg.sim.pid_reset_on_mode_change
        seen["controller"] = kw["controller"]
        raise StopIteration

    monkeypatch.setattr(paper_fly, "fly_paper", record)
    cfg = load_config()
    assert cfg.sim.pid_reset_on_mode_change  # the current firmware resets the PID
    prep = Prepared("circle", method, [np.zeros((2, 2))], object())
    with pytest.raises(StopIteration):
        fly_method(prep, cfg, tmp_path, 0, None)
    assert seen == {"reset": False, "controller": "pid"}
    assert firmware(method) == "2024.x" and firmware("ours") == "2026.08"
