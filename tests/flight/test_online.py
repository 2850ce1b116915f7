"""The online MPC on the closed loop: it cancels what the learned setpoints did not foresee."""

from __future__ import annotations

import numpy as np

from magnasketch.flight.online import OnlineCorrection


def _lag() -> np.ndarray:
    g = np.r_[np.zeros(3), np.exp(-np.arange(57) / 10.0)]  # 30 ms dead time, 0.1 s lag
    return g / g.sum()


def test_a_step_disturbance_is_cancelled_and_corrections_stay_bounded() -> None:
    g = _lag()
    oc = OnlineCorrection(np.zeros((600, 2)), g, horizon=40, reg=0.5, filter_s=0.1, max_m=0.01)
    y = np.zeros(600)
    for k in range(600):  # the plant: the closed loop's response to the corrections + 2 mm push
        y[k] = sum(g[j] * oc.u[k - j, 0] for j in range(min(len(g), k + 1)))
        y[k] += 0.002 if k >= 100 else 0.0
        oc.correct(k, np.array([y[k], 0.0]))
    assert abs(y[99]) < 1e-9 and abs(y[100] - 0.002) < 1e-9  # no correction before the push
    assert np.abs(y[250:]).max() < 1e-4  # cancelled within 1.5 s
    assert np.abs(oc.u[:, 1]).max() == 0.0  # nothing on the axis without error
    big = OnlineCorrection(np.zeros((300, 2)), g, max_m=0.003)
    for k in range(300):
        big.correct(k, np.array([0.05, 0.0]))  # an absurd 5 cm error: the bound holds
    assert np.linalg.norm(big.u, axis=1).max() <= 0.003 + 1e-12 and big.bounded > 0
    assert np.allclose(big.correct(299, np.array([np.nan, 0.0])), big.u[298])  # bad estimate


def test_the_flight_sequence_applies_the_correction(tmp_path) -> None:  # noqa: ANN001
    """Told that the drone should be 3 mm further in x than it flies, the online loop moves it:
    against the same flight told the truth, its setpoints sit ~3 mm further in x."""
    from magnasketch.board import BoardPose
    from magnasketch.config import load_config
    from magnasketch.flight.run import fly, make_backend
    from magnasketch.flightlog import MODES, read_flight_log
    from magnasketch.simspeed import circle_trajectory

    cfg = load_config()
    traj = circle_trajectory(400)
    start = (float(traj.pos[0, 0]), float(traj.pos[0, 1]))
    shifts = []
    for offset in (0.0, 0.003):
        nominal = traj.pos.copy()
        nominal[:, 0] += offset
        oc = OnlineCorrection(nominal, _lag(), filter_s=0.1)
        backend = make_backend("sim://", cfg, BoardPose(), seed=0, start_xy=start)
        out = tmp_path / f"off{offset}"
        fly(traj, backend, cfg, out, online=oc)
        assert oc.solves == len(traj)
        log = read_flight_log(out / "log.csv")
        draw = np.flatnonzero(log.col("mode") == MODES.index("draw"))
        late = draw[len(draw) // 2 :]
        shifts.append(log.col("sp_x")[late] - traj.pos[late - draw[0], 0])
    assert 0.0015 < np.median(shifts[1] - shifts[0]) < 0.0045
