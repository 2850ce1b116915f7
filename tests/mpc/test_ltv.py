"""MPC linearised along the reference: exact QP (vs Clarabel), and better drawing than hover."""

from __future__ import annotations

import dataclasses

import cvxpy as cp
import numpy as np
import pytest

from magnasketch.config import load_config, override
from magnasketch.drawing import Drawing
from magnasketch.model.dynamics import contact_batch
from magnasketch.model.params import pack
from magnasketch.mpc.boxqp import OPTIMAL
from magnasketch.mpc.ltv import _condensed, ltv_step, reference_model
from magnasketch.mpc.reference import reference_inputs, reference_states
from magnasketch.mpc.tracker import build_mpc, track
from magnasketch.planning.planner import plan


def _circle_reference(cfg):
    t = np.linspace(0, 2 * np.pi, 200)
    d = Drawing(strokes=(np.column_stack([0.06 * np.sin(t), 0.06 * np.cos(t)]),))
    return plan(d, cfg).reference


def _window(cfg, ref, N):
    mpc, _, p = build_mpc(cfg, N)
    X = reference_states(ref, p)
    U = reference_inputs(X, p, cfg.mpc.dt_s)
    A, B, d = reference_model(X, U, p, cfg.mpc.dt_s, cfg.mpc.substeps)
    return mpc, p, X, U, A, B, d


@pytest.mark.parametrize("offset", [0.0, 1.0])
def test_ltv_qp_is_exact_with_and_without_active_bounds(offset: float) -> None:
    cfg = override(load_config(), {"planning": {"speed_mps": 0.1, "smoothing_s": 0.0}})
    ref = _circle_reference(cfg)
    N = 15
    mpc, p, X, U, A, B, d = _window(cfg, ref, N)
    k0 = 120
    dx0 = np.zeros(12)
    dx0[0], dx0[6], dx0[8] = offset, -3 * offset, -offset  # far off, moving away: motors saturate
    lo = (cfg.model.u_min - U[k0 : k0 + N]).ravel()
    hi = (cfg.model.u_max - U[k0 : k0 + N]).ravel()
    du, status, _, _ = ltv_step(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, dx0, lo, hi, 1e-9, 500)
    H, g = _condensed(A, B, d, mpc.Q, mpc.Qf, mpc.R, k0, N, dx0)
    u = cp.Variable(len(g))
    prob = cp.Problem(
        cp.Minimize(0.5 * cp.quad_form(u, cp.psd_wrap(H)) + g @ u), [u >= lo, u <= hi]
    )
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert status == OPTIMAL
    active = int(np.sum((du.ravel() <= lo + 1e-9) | (du.ravel() >= hi - 1e-9)))
    assert (active > 0) == (offset > 0)
    assert np.abs(du.ravel() - u.value).max() < 1e-6


def test_reference_model_is_exact_along_a_consistent_reference() -> None:
    cfg = load_config()
    ref = _circle_reference(cfg)
    _, _, X, U, A, B, d = _window(cfg, ref, 10)
    # the reference inputs make the model follow the reference states closely: one-step position
    # defects of microns while drawing
    assert np.percentile(np.abs(d[:, 0:3]), 95) < 1e-5


def test_reference_carries_the_rotor_drag() -> None:
    """In free air the reference states and inputs are a trajectory of the model, rotor drag
    included: one-step velocity defects of micrometres per second (the drag alone is ~4e-5)."""
    cfg = load_config("cf21-free")
    assert cfg.model.rotor_drag_kg_per_rad > 0
    _, _, X, U, A, B, d = _window(cfg, _circle_reference(cfg), 10)
    assert np.median(np.abs(d[:, 6:8])) < 1e-6


def test_reference_linearisation_draws_closer_than_hover() -> None:
    base = load_config()
    ref = _circle_reference(base)
    p = pack(base.model)
    errs = {}
    for lin in ("reference", "hover"):
        cfg = dataclasses.replace(base, mpc=dataclasses.replace(base.mpc, linearization=lin))
        traj, summary = track(ref, cfg)
        ink = contact_batch(traj.x, p)[:, 0:2]
        down = ref.pen > 0.5
        errs[lin] = float(np.linalg.norm(ink[down] - ref.pos[down, :2], axis=1).mean())
        assert summary.tip_err_mean_m == pytest.approx(errs[lin], rel=1e-6, abs=1e-9)
    assert errs["reference"] < 0.5 * errs["hover"]
    assert errs["reference"] < 0.001
