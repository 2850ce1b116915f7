"""The flight sequence's paper profiles: where they fly, and what they refuse."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.errors import UserError
from magnasketch.flight.sequence import FlightSequence
from magnasketch.flight.simbackend import SimBackend, make_vehicle
from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.paper.fly import fly_paper
from magnasketch.simspeed import circle_trajectory


class _RadioBackend(SimBackend):
    """A backend that is not the in-process simulator (as a real drone's is not)."""

    name = "cflib"


def test_the_paper_profile_refuses_a_drone_that_is_not_the_built_in_simulator(
    tmp_path: Path,
) -> None:
    cfg = load_config()
    traj = circle_trajectory(50)
    backend = _RadioBackend(make_vehicle(cfg, noise="none"))
    seq = FlightSequence(backend, traj, cfg, tmp_path / "log.csv", profile="paper")
    with pytest.raises(UserError, match="built-in simulator only"):
        seq.run()
    assert not seq.airborne


def test_an_unknown_profile_is_refused(tmp_path: Path) -> None:
    cfg = load_config()
    with pytest.raises(UserError, match="unknown flight profile 'fast'"):
        FlightSequence(SimBackend(make_vehicle(cfg)), circle_trajectory(5), cfg,
                       tmp_path / "log.csv", profile="fast")  # fmt: skip


def test_the_paper_profile_holds_high_then_streams_every_sample_once(tmp_path: Path) -> None:
    cfg = load_config(overrides={"paper": {"hold_height_m": 0.018, "hold_s": 0.5}})
    traj = circle_trajectory(300)
    res = fly_paper(cfg, traj, tmp_path, noise="none")
    assert res.status == "ok"
    log = read_flight_log(res.log_path)
    mode = log.col("mode")
    hold, draw = mode == MODES.index("hold"), mode == MODES.index("draw")
    assert hold.sum() == 50 and draw.sum() == len(traj)
    # the held setpoint is the first sample 18 mm up (mm-truncated as cflib sends it)
    assert np.allclose(log.cols("sp_x", "sp_y", "sp_z")[hold], traj.pos[0] + [0, 0, 0.018],
                       atol=1e-3)  # fmt: skip
    assert np.allclose(log.cols("sp_x", "sp_y")[draw], traj.pos[:, :2], atol=1e-3)
    # the rows come after the step they commanded, 10 ms apart
    assert np.allclose(np.diff(log.col("t")[draw]), 0.01)
    # it took off and landed on the high-level commander: the landing ends on the floor
    assert log.col("true_z")[-1] < 0.0


def test_an_abort_in_the_paper_profile_lands_at_once(tmp_path: Path) -> None:
    cfg = load_config()
    traj = circle_trajectory(1500)
    backend = SimBackend(make_vehicle(cfg, noise="none", start_xy=(traj.pos[0, 0], traj.pos[0, 1])))
    seq = FlightSequence(backend, traj, cfg, tmp_path / "log.csv", profile="paper",
                         progress=lambda t: t > 8.0 and seq.request_abort("interrupted (Ctrl-C)"))  # fmt: skip
    res = seq.run()
    assert res.status == "aborted" and "Ctrl-C" in res.reason
    log = read_flight_log(tmp_path / "log.csv")
    draw = log.col("mode") == MODES.index("draw")
    assert 0 < draw.sum() < len(traj)  # it stopped drawing
    assert log.col("mode")[-1] == MODES.index("landed") and log.col("true_z")[-1] < 0.0
    assert not seq.airborne


def test_the_paper_profile_refuses_a_take_off_above_the_volume(tmp_path: Path) -> None:
    cfg = load_config(overrides={"paper": {"takeoff_height_m": 1.5}})
    backend = SimBackend(make_vehicle(cfg, noise="none"))
    with pytest.raises(UserError, match="take-off or the approach"):
        FlightSequence(backend, circle_trajectory(50), cfg, tmp_path / "log.csv",
                       profile="paper").run()  # fmt: skip
    assert not (tmp_path / "log.csv").exists()  # refused before anything was written
