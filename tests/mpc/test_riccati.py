"""The LTV window's Riccati solvers against the condensed QP they replace (same QP, same answer)."""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.config import load_config, override
from magnasketch.drawing import Drawing
from magnasketch.mpc.boxqp import OPTIMAL, solve_box_qp
from magnasketch.mpc.ltv import _condensed, ltv_step, reference_model
from magnasketch.mpc.reference import reference_inputs, reference_states
from magnasketch.mpc.riccati import PDAS_MAX_ITER, forward, gains, gradient
from magnasketch.mpc.tracker import build_mpc
from magnasketch.planning.planner import plan

N = 40


@pytest.fixture(scope="module")
def window():  # noqa: ANN201
    cfg = override(load_config(), {"planning": {"speed_mps": 0.1, "smoothing_s": 0.0}})
    t = np.linspace(0, 2 * np.pi, 200)
    ref = plan(Drawing(strokes=(np.column_stack([0.06 * np.sin(t), 0.06 * np.cos(t)]),)), cfg)
    mpc, _, p = build_mpc(cfg, N)
    X = reference_states(ref.reference, p)
    U = reference_inputs(X, p, cfg.mpc.dt_s)
    A, B, d = reference_model(X, U, p, cfg.mpc.dt_s, cfg.mpc.substeps)
    return cfg, mpc, U, A, B, d


def test_gradient_is_the_condensed_qps(window) -> None:  # noqa: ANN001
    cfg, mpc, U, A, B, d = window
    rng = np.random.default_rng(3)
    k0, dx0 = 50, rng.normal(size=12) * 0.01
    du = rng.normal(size=(N, 4)) * 0.01
    K, kff = np.zeros((N, 4, 12)), -du  # the "policy" that applies du whatever the state
    X = np.empty((N + 1, 12))
    out = np.empty((N, 4))
    forward(A, B, d, k0, N, dx0, K, kff, out, X)
    grad = np.empty((N, 4))
    gradient(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, out, X, grad)
    H, g = _condensed(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, dx0)
    want = H @ du.ravel() + g
    assert np.abs(grad.ravel() - want).max() < 1e-9 * np.abs(want).max()


def test_fixed_inputs_stay_at_their_values_and_the_rest_is_optimal(window) -> None:  # noqa: ANN001
    cfg, mpc, U, A, B, d = window
    k0, dx0 = 20, np.full(12, 0.01)
    fixed = np.zeros((N, 4), np.bool_)
    fixed[::3, 1] = True
    bval = np.where(fixed, 0.002, 0.0)
    K, kff = np.empty((N, 4, 12)), np.empty((N, 4))
    gains(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, fixed, bval, K, kff)
    du, X, grad = np.empty((N, 4)), np.empty((N + 1, 12)), np.empty((N, 4))
    forward(A, B, d, k0, N, dx0, K, kff, du, X)
    gradient(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, du, X, grad)
    np.testing.assert_allclose(du[fixed], bval[fixed], rtol=0, atol=1e-15)
    H, g = _condensed(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, dx0)
    assert np.abs(grad[~fixed]).max() < 1e-9 * (1 + np.abs(g).max())


@pytest.mark.parametrize("offset", [1.0, 1.5])
def test_bounded_window_by_the_active_set_on_riccati_equals_the_condensed_solver(
    window, offset: float  # noqa: ANN001
) -> None:
    cfg, mpc, U, A, B, d = window
    k0 = 120
    dx0 = np.zeros(12)
    dx0[0], dx0[6], dx0[8] = offset, -3 * offset, -offset  # far off, moving away: motors saturate
    lo = (cfg.model.u_min - U[k0 : k0 + N]).ravel()
    hi = (cfg.model.u_max - U[k0 : k0 + N]).ravel()
    du, status, it, res = ltv_step(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, dx0, lo, hi, 1e-9, 500)
    assert status == OPTIMAL and res <= 1e-9
    assert 0 < it <= PDAS_MAX_ITER  # solved without the condensed fallback
    H, g = _condensed(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, dx0)
    Hinv = np.linalg.inv(H)
    ref, st, _, _ = solve_box_qp(H, Hinv, g, lo, hi, np.clip(-Hinv @ g, lo, hi), 1e-9, 5000)
    assert st == OPTIMAL
    active = (du.ravel() <= lo + 1e-12) | (du.ravel() >= hi - 1e-12)
    assert active.sum() > 0
    assert np.abs(du.ravel() - ref).max() < 1e-7
