"""Receding-horizon tracking of a reference: the paper's offline MPC, solved exactly and fast.

At every step the condensed QP over the next N inputs is solved from the current state, the first
input is applied to the nonlinear RK4 model, and the window moves one step (the reference is padded
with its last state). The result is a dynamically feasible full-state trajectory with its inputs.
The reference's full states and inputs are built in :mod:`magnasketch.mpc.reference`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from magnasketch.config import Config
from magnasketch.errors import SolverError, UserError
from magnasketch.model import params as plant_params
from magnasketch.model.dynamics import contact_batch, rk4_steps, state_derivative
from magnasketch.model.dynamics import step_each as rollout_each
from magnasketch.model.equilibrium import hover
from magnasketch.model.errorstate import difference, difference_rows
from magnasketch.model.linearize import LinearModel, dlqr, linearize
from magnasketch.mpc.boxqp import OPTIMAL, STATUS_NAMES
from magnasketch.mpc.condensed import CondensedMPC, mpc_step
from magnasketch.mpc.reference import (
    consistent,
    padded_at_rest,
    reference_inputs,
    reference_states,
)
from magnasketch.reference import Reference
from magnasketch.trajectory import Trajectory


@dataclass(frozen=True)
class TrackSummary:
    """What the optimiser reports: errors in m, times in s."""

    steps: int
    horizon: int
    pos_err_mean_m: float
    pos_err_max_m: float
    pos_err_mean_after_m: float
    saturated_steps: int
    solve_median_s: float
    solve_p99_s: float
    total_s: float
    max_iterations: int
    max_kkt_residual: float
    tip_err_mean_m: float | None = None
    note: str | None = None

    def lines(self) -> list[str]:
        """Human-readable summary lines."""
        return ([f"note: {self.note}"] if self.note else []) + [
            f"steps {self.steps}, horizon {self.horizon}",
            f"position error vs reference: mean {self.pos_err_mean_m * 1e3:.2f} mm, "
            f"max {self.pos_err_max_m * 1e3:.2f} mm, mean after the first 50 steps "
            f"{self.pos_err_mean_after_m * 1e3:.2f} mm",
            *(
                [f"stylus tip vs reference while drawing: mean {self.tip_err_mean_m * 1e3:.2f} mm"]
                if self.tip_err_mean_m is not None
                else []
            ),
            f"steps with a motor command at its bound: {self.saturated_steps}",
            f"QP solve per step: median {self.solve_median_s * 1e3:.3f} ms, "
            f"p99 {self.solve_p99_s * 1e3:.3f} ms (max {self.max_iterations} active-set iterations, "
            f"KKT residual <= {self.max_kkt_residual:.1e})",
            f"total {self.total_s:.3f} s",
        ]


def cost_matrices(cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """Q (12, 12) and R (4, 4) from the maximum allowed deviations: diag(1 / dev^2)."""
    c = cfg.mpc
    dev = np.array(
        [c.max_dev_position_m] * 3
        + [c.max_dev_attitude_rad] * 3
        + [c.max_dev_velocity_mps] * 3
        + [c.max_dev_rate_radps] * 3
    )
    return np.diag(1.0 / dev**2), np.eye(4) / c.max_dev_u**2


@dataclass(frozen=True)
class WindowCosts:
    """What the MPC linearised along the reference needs of :class:`CondensedMPC`: the costs Q
    (12, 12), R (4, 4), Qf (12, 12), the horizon N (steps) and the solver's tolerance and
    iteration limit (the hover-linearised condensed QP is never built for it)."""

    Q: np.ndarray
    R: np.ndarray
    Qf: np.ndarray
    N: int
    tol: float
    max_iter: int = 500


def window_costs(cfg: Config, horizon: int | None = None) -> tuple[WindowCosts, np.ndarray]:
    """(costs of the MPC for ``cfg``, packed nonlinear params), without the condensed QP."""
    m = cfg.model
    p = plant_params.pack(m)
    x_eq, u_eq = hover(m, z=1.0)
    lin = linearize(plant_params.without_friction(p), x_eq, u_eq, cfg.mpc.dt_s)
    Q, R = cost_matrices(cfg)
    Qf = dlqr(lin.A, lin.B, Q, R)[1] if cfg.mpc.terminal == "lqr" else 10 * Q
    N = horizon or cfg.mpc.horizon
    if N < 2 or N > 500:
        raise UserError(f"horizon must be between 2 and 500 steps, got {N}")
    return WindowCosts(Q, R, Qf, N, cfg.mpc.tolerance), p


def build_mpc(
    cfg: Config, horizon: int | None = None
) -> tuple[CondensedMPC, LinearModel, np.ndarray]:
    """The cached MPC for ``cfg``: (mpc, linear model about free hover, packed nonlinear params)."""
    costs, p = window_costs(cfg, horizon)
    m = cfg.model
    x_eq, u_eq = hover(m, z=1.0)
    lin = linearize(plant_params.without_friction(p), x_eq, u_eq, cfg.mpc.dt_s)
    Q, R, Qf, N = costs.Q, costs.R, costs.Qf, costs.N
    mpc = CondensedMPC(
        A=lin.A,
        B=lin.B,
        Q=Q,
        R=R,
        Qf=Qf,
        N=N,
        du_min=np.full(4, m.u_min) - u_eq,
        du_max=np.full(4, m.u_max) - u_eq,
        tol=cfg.mpc.tolerance,
    )
    return mpc, lin, p


def prepare_windows(
    ref: Reference,
    cfg: Config,
    mpc: CondensedMPC,
    lin: LinearModel,
    xref: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(base state, targets r, affine offsets c, reference input deviations ur), each padded by
    N + 1 rows past the reference's end (holding its last position at rest). ``xref``: the
    reference's states (:func:`reference_states`) if already built."""
    p = plant_params.pack(cfg.model)
    h, N = cfg.mpc.dt_s, mpc.N
    base = lin.x_eq.copy()
    base[0:3] = 0.0
    xpad = padded_at_rest(reference_states(ref, p) if xref is None else xref, N + 1)
    xpad[len(ref) :, 3:7] = lin.x_eq[3:7]
    r = difference_rows(xpad, base)
    if cfg.mpc.affine_correction:
        nxt = rollout_each(xpad, lin.u_eq, p, h)
        c = difference_rows(nxt, base) - r @ lin.A.T
        ur = reference_inputs(xpad, p, h) - lin.u_eq
    else:
        c = np.zeros_like(r)
        ur = np.zeros((len(r), 4))
    return base, r, c, ur


@dataclass
class Rollout:
    """The receding-horizon loop's state and outputs, filled step by step: states ``X`` (T, 13)
    and inputs ``U`` (T, 4) of the nonlinear model, and per step the QP's solve time ``times``
    (s), active-set ``iters`` and KKT residual ``kkt``. The model (packed params ``p``) is
    integrated over ``h`` s in ``substeps`` RK4 steps; ``progress(done, total)`` every 25 steps."""

    p: np.ndarray
    h: float
    substeps: int
    progress: Callable[[int, int], None] | None
    X: np.ndarray
    U: np.ndarray
    times: np.ndarray
    iters: np.ndarray
    kkt: np.ndarray

    @classmethod
    def start(
        cls,
        x0: np.ndarray,
        steps: int,
        p: np.ndarray,
        cfg: Config,
        progress: Callable[[int, int], None] | None,
    ) -> Rollout:
        """Empty outputs for ``steps`` steps from state ``x0`` (13,), stepped as ``cfg.mpc`` says."""
        X = np.empty((steps, 13))
        X[0] = x0
        return cls(
            p, cfg.mpc.dt_s, cfg.mpc.substeps, progress, X, np.empty((steps, 4)),
            np.empty(steps), np.empty(steps, dtype=int), np.empty(steps),
        )  # fmt: skip

    def solved(self, k: int, t0: float, status: int, iterations: int, residual: float) -> None:
        """Record step ``k``'s QP (started at ``time.perf_counter()`` ``t0``); raise SolverError
        unless it was solved exactly."""
        self.times[k] = time.perf_counter() - t0
        if status != OPTIMAL:
            raise SolverError(
                f"QP at step {k} not solved exactly: {STATUS_NAMES[status]} "
                f"(KKT residual {residual:.2e})"
            )
        self.iters[k], self.kkt[k] = iterations, residual

    def apply(self, k: int, u: np.ndarray) -> None:
        """Apply the motor commands ``u`` (4,) at step ``k``: integrate the model to step k + 1."""
        T = len(self.X)
        self.U[k] = u
        if k + 1 < T:
            self.X[k + 1] = rk4_steps(self.X[k], u, self.p, self.h / self.substeps, self.substeps)
        if self.progress is not None and (k % 25 == 0 or k == T - 1):
            self.progress(k + 1, T)


def track(
    ref: Reference,
    cfg: Config,
    horizon: int | None = None,
    x0: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[Trajectory, TrackSummary]:
    """Optimise a full-state trajectory that tracks ``ref`` (see module docstring)."""
    if len(ref) < 2:
        raise UserError("reference needs at least two samples")
    if abs(ref.dt - cfg.mpc.dt_s) > 1e-6:
        raise UserError(
            f"reference is sampled every {ref.dt:g} s but the MPC step is {cfg.mpc.dt_s:g} s: "
            "re-plan with the same dt or set mpc.dt_s"
        )
    ref, note = consistent(ref)
    t_start = time.perf_counter()
    T = len(ref)
    if cfg.mpc.linearization == "reference":
        costs, p = window_costs(cfg, horizon)
        xref = reference_states(ref, p)
        run = Rollout.start(xref[0] if x0 is None else x0, T, p, cfg, progress)
        _track_ltv(xref, cfg, costs, run)
        N = costs.N
    else:
        mpc, lin, p = build_mpc(cfg, horizon)
        xref = reference_states(ref, p)
        run = Rollout.start(xref[0] if x0 is None else x0, T, p, cfg, progress)
        _track_hover(mpc, lin, prepare_windows(ref, cfg, mpc, lin, xref), run)
        N = mpc.N
    X, U = run.X, run.U
    acc = np.array([state_derivative(X[k], U[k], p)[7:10] for k in range(T)])
    err = np.linalg.norm(X[:, 0:3] - ref.pos, axis=1)
    tip_err = None
    down = ref.pen > 0.5
    if int(p[plant_params.CONTACT]) == 2 and down.any():
        ink = contact_batch(X, p)[:, 0:2] - p[[plant_params.TIPX, plant_params.TIPY]]
        tip_err = float(np.linalg.norm(ink[down] - ref.pos[down, 0:2], axis=1).mean())
    m = cfg.model
    sat = int(np.sum(np.any((U <= m.u_min + 1e-9) | (U >= m.u_max - 1e-9), axis=1)))
    summary = TrackSummary(
        steps=T,
        horizon=N,
        pos_err_mean_m=float(err.mean()),
        pos_err_max_m=float(err.max()),
        pos_err_mean_after_m=float(err[min(50, T - 1) :].mean()),
        saturated_steps=sat,
        solve_median_s=float(np.median(run.times)),
        solve_p99_s=float(np.percentile(run.times, 99)),
        total_s=time.perf_counter() - t_start,
        max_iterations=int(run.iters.max()),
        max_kkt_residual=float(run.kkt.max()),
        tip_err_mean_m=tip_err,
    )
    return Trajectory(t=ref.t.copy(), x=X, acc=acc, u=U), replace(summary, note=note)


def _track_hover(
    mpc: CondensedMPC,
    lin: LinearModel,
    windows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    run: Rollout,
) -> None:
    """Receding horizon with the cached hover-linearised condensed QP (``windows``: from
    :func:`prepare_windows`)."""
    base, r, c, ur = windows
    N, T = mpc.N, len(run.X)
    warm = np.zeros(4 * N)
    for k in range(T):
        t0 = time.perf_counter()
        if k == 0:
            g = mpc.linear_term(
                difference(run.X[k], base), r[k + 1 : k + 1 + N], c[k : k + N], ur[k : k + N]
            )
            warm = -(mpc.Hinv @ g)
        dU, status, it, res = mpc_step(
            run.X[k], base, r[k + 1 : k + 1 + N], c[k : k + N], ur[k : k + N],
            mpc.A, mpc.B, mpc.Q, mpc.Qf, mpc.R, mpc.H, mpc.Hinv, mpc.lb, mpc.ub, warm, mpc.tol, mpc.max_iter,
        )  # fmt: skip
        run.solved(k, t0, status, it, res)
        run.apply(k, lin.u_eq + dU[:4])
        warm[:-4] = dU[4:]
        warm[-4:] = dU[-4:]


def _track_ltv(xref: np.ndarray, cfg: Config, mpc: WindowCosts, run: Rollout) -> None:
    """Receding horizon with the model linearised along the reference states ``xref`` (T, 13)
    (see mpc/ltv.py)."""
    from magnasketch.mpc.ltv import ltv_step, reference_model

    N, T, h, p = mpc.N, len(run.X), run.h, run.p
    xpad = padded_at_rest(xref, N + 1)
    upad = reference_inputs(xpad, p, h)
    A, B, d = reference_model(xpad, upad, p, h, run.substeps)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(d))):
        raise SolverError(
            "the model linearised along the reference is not finite: the stylus contact is too stiff "
            "for the MPC step; raise mpc.substeps or lower planning.preload_m"
        )
    m = cfg.model
    lo, hi = m.u_min - upad, m.u_max - upad
    for k in range(T):
        t0 = time.perf_counter()
        try:
            du, status, it, res = ltv_step(
                A, B, d, mpc.Q, mpc.Qf, mpc.R, k, N, difference(run.X[k], xpad[k]),
                lo[k : k + N].ravel(), hi[k : k + N].ravel(), mpc.tol, mpc.max_iter,
            )  # fmt: skip
        except np.linalg.LinAlgError:
            raise SolverError(
                f"QP at step {k} is ill-conditioned (the drone has left the reference far behind): "
                "check the reference's speed and acceleration against the preset"
            ) from None
        run.solved(k, t0, status, it, res)
        run.apply(k, upad[k] + du[0])
