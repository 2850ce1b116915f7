"""The exact QP solver against Clarabel, and the tracker on the paper's references."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.mpc.boxqp import OPTIMAL, solve_box_qp
from magnasketch.mpc.tracker import build_mpc, track
from magnasketch.reference import read_reference


def _clarabel(H, g, lb, ub):
    u = cp.Variable(len(g))
    prob = cp.Problem(
        cp.Minimize(0.5 * cp.quad_form(u, cp.psd_wrap(H)) + g @ u), [u >= lb, u <= ub]
    )
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert prob.status == "optimal"
    return u.value


@pytest.mark.parametrize("seed", range(6))
def test_box_qp_matches_clarabel_with_active_bounds(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 40
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.5 * np.eye(n)
    g = rng.normal(size=n) * 5
    lb, ub = -np.abs(rng.normal(size=n)) * 0.3, np.abs(rng.normal(size=n)) * 0.3
    U, status, _, res = solve_box_qp(H, np.linalg.inv(H), g, lb, ub, np.zeros(n), 1e-9, 500)
    ref = _clarabel(H, g, lb, ub)
    assert status == OPTIMAL and res < 1e-9
    n_active = int(np.sum((U <= lb + 1e-9) | (U >= ub - 1e-9)))
    assert n_active >= 3  # the bounds really bind
    assert np.abs(U - ref).max() < 1e-6


@pytest.mark.parametrize("horizon", [20, 75])
def test_mpc_qp_matches_clarabel_when_saturated(horizon: int) -> None:
    cfg = load_config("cf21")
    mpc, lin, _ = build_mpc(cfg, horizon)
    n = lin.A.shape[0]
    dx0 = np.zeros(n)
    dx0[0] = 0.5  # half a metre off: the motors saturate
    dx0[7] = -1.0
    r = np.zeros((horizon, n))
    c = np.zeros((horizon, n))
    dU, status, _, _ = mpc.solve(dx0, r, c)
    g = mpc.linear_term(dx0, r, c)
    ref = _clarabel(mpc.H, g, mpc.lb, mpc.ub)
    assert status == OPTIMAL
    assert np.sum((dU.ravel() <= mpc.lb + 1e-9) | (dU.ravel() >= mpc.ub - 1e-9)) >= 3
    assert np.abs(dU.ravel() - ref).max() < 1e-6


def test_unconstrained_mpc_equals_finite_horizon_lqr() -> None:
    cfg = load_config("cf21")
    N = 20
    mpc, lin, _ = build_mpc(cfg, N)
    dx0 = np.zeros(12)
    dx0[0], dx0[4] = 0.002, 0.01
    dU, status, _, _ = mpc.solve(dx0, np.zeros((N, 12)), np.zeros((N, 12)))
    A, B, Q, R, P = lin.A, lin.B, mpc.Q, mpc.R, mpc.Qf
    for _ in range(N - 1):  # backward Riccati recursion
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
    K0 = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    assert status == OPTIMAL
    assert np.abs(dU[0] - (-K0 @ dx0)).max() < 1e-9


@pytest.mark.parametrize(
    ("name", "horizon"),
    [("f8_FD_newstart", 20), ("circle_FD", 20), ("cloud_curve", 20), ("f8_FD_newstart", 75)],
)
def test_tracks_papers_references_below_3mm(paper_dir, name: str, horizon: int) -> None:
    ref = read_reference(paper_dir / "waypoints" / f"{name}.csv")
    traj, summary = track(ref, load_config("cf21"), horizon=horizon)
    assert summary.pos_err_mean_after_m < 0.003  # the paper: < 3 mm after the first steps
    assert summary.max_kkt_residual < 1e-9
    assert len(traj) == len(ref) and np.all(np.isfinite(traj.x))
    m = load_config("cf21").model
    assert traj.u.min() >= m.u_min - 1e-9 and traj.u.max() <= m.u_max + 1e-9
    # accelerations come from the model (not a mis-scaled difference): in the drawing plane they
    # match the rollout's velocity change
    dv = np.diff(traj.vel[:, :2], axis=0) / traj.dt
    mid = 0.5 * (traj.acc[1:, :2] + traj.acc[:-1, :2])
    assert np.mean(np.abs(dv - mid)) < 0.1 * np.mean(np.abs(dv)) + 1e-3


def test_paper_preset_tracks_with_its_relaxed_bounds(paper_dir) -> None:
    ref = read_reference(paper_dir / "waypoints" / "circle_FD.csv")
    traj, summary = track(ref, load_config("paper"))
    assert summary.horizon == 75
    assert traj.u.mean() > 3.0  # hover needs ~3.96 with the 2 N magnet
    assert summary.pos_err_mean_after_m < 0.005
