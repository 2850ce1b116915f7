"""A refine flight that goes bad lands early and is not learned from; Ctrl-C lands and keeps the
best setpoints so far."""

from __future__ import annotations

import csv
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from refine_helpers import Wrapped, nominal_config, perturbed_config, sim_backends

from magnasketch.board import BoardPose
from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.refine import LearningSettings, read_draw_output, refine
from magnasketch.trajectory import read_trajectory

DRAW_ROWS_BEFORE_FAULT = 60
"""Setpoints on the board (0.6 s of drawing) before the fault is injected."""


class _OnTheBoard(Wrapped):
    """Counts the setpoints sent on the board (z <= 0: drawing) and calls :meth:`fault` once
    ``DRAW_ROWS_BEFORE_FAULT`` have gone."""

    def __init__(self, inner: Any) -> None:
        super().__init__(inner)
        self.drawn = 0

    def send_full_state(self, pos, vel, acc, quat_xyzw, rates_radps) -> None:  # noqa: ANN001
        if pos[2] <= 0.0:
            self.drawn += 1
        if self.drawn > DRAW_ROWS_BEFORE_FAULT:
            pos = self.fault(np.array(pos, float))
        self.inner.send_full_state(pos, vel, acc, quat_xyzw, rates_radps)

    def fault(self, pos: np.ndarray) -> np.ndarray:
        return pos


class _Gust(_OnTheBoard):
    """A disturbance: from then on the drone is pushed 2.5 cm sideways (as if the setpoints were
    off; the flight's own setpoints and log are unchanged)."""

    def fault(self, pos: np.ndarray) -> np.ndarray:
        return pos + [0.025, 0.0, 0.0]


def _start(d: Any) -> tuple[float, float]:
    return float(d.setpoints.pos[0, 0]), float(d.setpoints.pos[0, 1])


def test_a_flight_that_leaves_the_bound_lands_early_and_is_not_learned_from(
    folder: Path, model
) -> None:  # noqa: ANN001, E501
    cfg = nominal_config()
    d = read_draw_output(folder)
    st = LearningSettings()
    res = refine(d, cfg, BoardPose(), sim_backends(perturbed_config(cfg), _start(d),
                 lambda k, b: _Gust(b) if k == 2 else b), flights=3, model=model,
                 settings=st, say=lambda s: None)  # fmt: skip
    bad = res.records[1]
    assert bad.status == "aborted" and bad.aborted and not bad.learned
    assert "from the drawing" in bad.reason and "10 mm" in bad.reason
    log = read_flight_log(folder / "refine" / "flight_2" / "log.csv")
    modes = log.col("mode").astype(int)
    draw_rows = int((modes == MODES.index("draw")).sum())
    assert DRAW_ROWS_BEFORE_FAULT < draw_rows < len(d.setpoints) - 50  # it left the drawing early
    assert MODES.index("abort") in modes and modes[-1] == MODES.index("landed")
    # the next flight re-learned from the best (flight 1) with half the gain (x, y: the height
    # is also held at its floor in places, which halving does not scale)
    flown = [read_trajectory(folder / "refine" / f"flight_{k}" / "setpoints.csv").command[:, 0:2]
             for k in (1, 2, 3)]  # fmt: skip
    assert np.abs(flown[1] - flown[0]).max() > 1e-4
    assert np.allclose(flown[2] - flown[0], 0.5 * (flown[1] - flown[0]), atol=1e-7)
    assert res.best_flight in (1, 3) and res.records[2].status == "landed"
    rows = list(csv.DictReader((folder / "refine" / "summary.csv").open()))
    assert (rows[1]["aborted"], rows[1]["learned"]) == ("1", "0")


class _CtrlC(_OnTheBoard):
    """Ctrl-C while drawing: ``how`` 'signal' (SIGINT: fly's handler asks the flight to abort)
    or 'raise' (a KeyboardInterrupt out of the backend, as Python delivers it elsewhere)."""

    how = "signal"

    def fault(self, pos: np.ndarray) -> np.ndarray:
        if self.drawn == DRAW_ROWS_BEFORE_FAULT + 1:
            if self.how == "raise":
                self.drawn += 1
                raise KeyboardInterrupt
            signal.raise_signal(signal.SIGINT)
        return pos


@pytest.mark.parametrize("how", ["signal", "raise"])
def test_ctrl_c_lands_and_keeps_what_was_learned(folder: Path, model, how: str) -> None:  # noqa: ANN001
    cfg = nominal_config()
    d = read_draw_output(folder)
    before = read_trajectory(folder / "setpoints.csv").command
    _CtrlC.how = how
    vehicles: list[Any] = []

    def wrap(k: int, b: Any) -> Any:
        vehicles.append(b.vehicle)
        return _CtrlC(b) if k == 3 else b

    backends = sim_backends(perturbed_config(cfg), _start(d), wrap)
    if how == "raise":
        with pytest.raises(KeyboardInterrupt):
            refine(d, cfg, BoardPose(), backends, flights=3, model=model, say=lambda s: None)
    else:
        res = refine(d, cfg, BoardPose(), backends, flights=3, model=model, say=lambda s: None)
        assert res.records[2].status == "interrupted" and "Ctrl-C" in res.stopped
    assert len(vehicles) == 3  # no flight after the interrupted one
    log = read_flight_log(folder / "refine" / "flight_3" / "log.csv")
    modes = log.col("mode").astype(int)
    assert modes[-1] in (MODES.index("landed"), MODES.index("land"))
    assert vehicles[2].true_state()[2] < 0.02  # the drone is down
    rows = list(csv.DictReader((folder / "refine" / "summary.csv").open()))
    assert [r["flight"] for r in rows] == ["1", "2", "3"]
    assert rows[2]["learned"] == "0" and rows[2]["aborted"] == "1"
    # flight 2 learned from flight 1 and was better: its setpoints are the ones written back
    assert rows[1]["learned"] == "1"
    kept = read_trajectory(folder / "setpoints.csv").command
    f2 = read_trajectory(folder / "refine" / "flight_2" / "setpoints.csv").command
    assert np.allclose(kept, f2) and not np.allclose(kept, before)
    assert np.allclose(read_trajectory(folder / "setpoints.before-refine.csv").command, before)


def test_not_wiping_the_board_stops_after_the_flight_flown(folder: Path, model) -> None:  # noqa: ANN001
    cfg = nominal_config()
    d = read_draw_output(folder)
    before = (folder / "setpoints.csv").read_text()
    asked: list[int] = []

    def confirm(k: int) -> bool:
        asked.append(k)
        return False

    res = refine(d, cfg, BoardPose(), sim_backends(perturbed_config(cfg), _start(d)), flights=3,
                 model=model, confirm=confirm, say=lambda s: None)  # fmt: skip
    assert asked == [2] and len(res.records) == 1 and "not wiped" in res.stopped
    assert res.best_flight == 1 and not res.written  # flight 1 flew draw's own setpoints
    assert (folder / "setpoints.csv").read_text() == before
    assert not (folder / "setpoints.before-refine.csv").exists()
