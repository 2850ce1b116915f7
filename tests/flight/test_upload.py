"""Uploaded piecewise polynomials: fitted within tolerance, run by the simulated HL commander."""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.errors import UserError
from magnasketch.firmware.hl_planner import Planner
from magnasketch.flight import ppoly


def _circle(n: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * 0.01
    w = 2 * np.pi / 10.0
    pos = np.column_stack([0.1 * np.cos(w * t), 0.1 * np.sin(w * t), np.full(n, -0.002)])
    return t, pos


def test_fit_stays_within_tolerance_is_smooth_and_respects_the_memory() -> None:
    t, pos = _circle()
    pieces = ppoly.fit(t, pos, 1e-4)
    assert 1 < len(pieces) <= ppoly.MAX_PIECES == 31
    p, v, a = ppoly.evaluate(pieces, t)
    assert np.abs(p - pos).max() <= 1e-4 + 1e-9
    w = 2 * np.pi / 10.0
    assert np.abs(np.linalg.norm(v[:, :2], axis=1) - 0.1 * w).max() < 0.003  # the true speed
    ends = np.cumsum([q.duration_s for q in pieces])[:-1]  # C2 across the knots
    for e in ends:
        lo, hi = ppoly.evaluate(pieces, np.array([e - 1e-7, e + 1e-7]))[2]
        assert np.abs(lo - hi).max() < 1e-3
    wiggle = pos + 3e-4 * np.sin(2 * np.pi * 8 * t)[:, None]  # 8 Hz: far more than 31 pieces
    with pytest.raises(UserError, match="trajectory memory"):
        ppoly.fit(t, wiggle, 1e-4)


def test_the_planner_runs_uploaded_pieces_then_holds_the_end() -> None:
    t, pos = _circle(300)
    pieces = ppoly.fit(t, pos, 1e-4)
    pl = Planner()
    assert pl.start_trajectory([(q.duration_s, q.coef) for q in pieces], 5.0)
    for tk in (0.0, 0.5, 1.234, 2.99):
        ev = pl.evaluate(5.0 + tk)
        assert ev is not None
        np.testing.assert_allclose(ev[0], ppoly.evaluate(pieces, np.array([tk]))[0][0], atol=1e-12)
    end = pl.evaluate(5.0 + 100.0)
    assert end is not None and np.allclose(end[0], pos[-1], atol=1e-4)
    assert pl.go_to((0.0, 0.0, 0.3), 0.0, 1.0, 6.0)  # a go_to takes over from the trajectory
    assert not pl._pieces


def test_an_uploaded_simulated_flight_draws(tmp_path) -> None:  # noqa: ANN001
    import dataclasses

    from magnasketch.board import BoardPose
    from magnasketch.config import load_config
    from magnasketch.flight.run import fly, make_backend
    from magnasketch.simspeed import circle_trajectory

    cfg = load_config()
    cfg = dataclasses.replace(
        cfg, flight=dataclasses.replace(cfg.flight, upload=True, setpoints="trajectory"),
        sim=dataclasses.replace(cfg.sim, noise="none"),
    )  # fmt: skip
    traj = circle_trajectory(600)
    backend = make_backend("sim://", cfg, BoardPose(), seed=0, start_xy=tuple(traj.pos[0, :2]))
    res = fly(traj, backend, cfg, tmp_path)
    assert res.status == "landed", res.status
    assert any("uploaded" in e for _, e in res.events)
    from magnasketch.flightlog import MODES, read_flight_log

    log = read_flight_log(tmp_path / "log.csv")
    draw = log.col("mode") == MODES.index("draw")
    assert draw.sum() == len(traj)
    err = np.linalg.norm(log.cols("est_x", "est_y")[draw] - traj.pos[:, :2], axis=1)
    assert np.median(err) < 0.01  # the high-level commander flew the circle (Mellinger lag only)
