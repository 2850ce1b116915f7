"""Receding-horizon tracking of a reference: the paper's offline MPC, solved exactly and fast.

At every step the condensed QP over the next N inputs is solved from the current state, the first
input is applied to the nonlinear RK4 model, and the window moves one step (the reference is padded
with its last state). The result is a dynamically feasible full-state trajectory with its inputs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from magnasketch.config import Config
from magnasketch.errors import SolverError, UserError
from magnasketch.filters import moving_average
from magnasketch.model import params as P
from magnasketch.model.attitude import quat_conj, quat_mul, thrust_attitude, to_body
from magnasketch.model.dynamics import contact_batch, rk4_steps, rotor_drag_equal, state_derivative
from magnasketch.model.dynamics import step_each as rollout_each
from magnasketch.model.equilibrium import hover
from magnasketch.model.errorstate import difference, difference_rows
from magnasketch.model.linearize import LinearModel, dlqr, linearize
from magnasketch.mpc.boxqp import OPTIMAL, STATUS_NAMES
from magnasketch.mpc.condensed import CondensedMPC, mpc_step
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


def consistent(ref: Reference, rtol: float = 0.2) -> tuple[Reference, str | None]:
    """``ref`` itself if its velocities match its positions, else a copy whose velocity and
    acceleration are differentiated from the positions (the paper's waypoint files carry velocities
    10x smaller than their positions imply), with a note saying so."""
    v_pos = np.gradient(ref.pos, ref.dt, axis=0)
    scale = max(float(np.abs(v_pos).max()), 1e-6)
    if float(np.abs(ref.vel - v_pos).max()) <= rtol * scale:
        return ref, None
    acc = moving_average(np.gradient(v_pos, ref.dt, axis=0), 7)
    note = (
        "reference velocities do not match its positions (max "
        f"{np.abs(ref.vel).max():.3g} m/s written, {scale:.3g} m/s implied): using velocities "
        "and accelerations differentiated from the positions"
    )
    return replace(ref, vel=v_pos, acc=acc), note


MAX_REFERENCE_TILT_RAD = np.radians(20.0)


def reference_states(ref: Reference, p: np.ndarray, iterations: int = 4) -> np.ndarray:
    """Dynamically consistent full 13-states (T, 13) for a reference of ink positions.

    ``ref.pos`` is where the stylus should draw (for a level drone at rest, the state position
    itself). The attitude points the thrust along m (a + g z) - F_contact - F_drag (differential
    flatness, with the stylus's normal, magnet and friction forces and the rotor drag at that
    state) with the reference yaw; the body rates follow from consecutive attitudes; the centre of
    mass is shifted horizontally so that the tilted, deflected stylus tip (not the body) lands on
    the reference, with the velocity of the shifted path. The attitude keeps the reference's acceleration: differentiating the shift again
    would invert the tip's pendulum coupling (x_tip = x - (L/g) d2x/dt2), singular near sqrt(g/L);
    the neglected term is of order (L/g)^2 d4x/dt4, microns for a drawing. Iterated because the
    contact force depends on the state.
    """
    n = len(ref)
    dt = ref.dt
    X = np.zeros((n, 13))
    X[:, 0:3] = ref.pos
    X[:, 3] = 1.0
    X[:, 7:10] = ref.vel
    acc = ref.acc
    level = np.array([p[P.TIPX], p[P.TIPY]])
    g = np.array([0.0, 0.0, p[P.GRAV]])
    physical = int(p[P.CONTACT]) == 2
    drag = np.zeros((n, 3))
    for _ in range(iterations if physical or p[P.DRAG] else 1):
        # contact forces for the planned tip motion: rates and the shift's velocity would feed back
        # into friction, whose direction is ill-defined at rest
        Xc = X.copy()
        Xc[:, 7:10] = ref.vel
        Xc[:, 10:13] = 0.0
        contact = contact_batch(Xc, p)
        f = p[P.MASS] * (acc + g) - contact[:, 5:8] - drag
        horiz = np.linalg.norm(f[:, 0:2], axis=1)
        cap = np.maximum(f[:, 2], 1e-9) * np.tan(MAX_REFERENCE_TILT_RAD)
        f[:, 0:2] *= np.minimum(1.0, cap / np.maximum(horiz, 1e-12))[:, None]
        q = thrust_attitude(f / p[P.MASS] - g, ref.yaw, p[P.GRAV])
        X[:, 3:7] = q
        if n > 1:
            dq = quat_mul(quat_conj(q[:-1]), q[1:])
            w = 2.0 * dq[:, 1:4] * np.sign(dq[:, 0:1]) / dt
            X[:-1, 10:13] = w
            X[-1, 10:13] = w[-1]
        if physical and n > 2:  # put the tip, not the body, on the path
            Xc[:, 3:7] = q
            tip = contact_batch(Xc, p)[:, 0:2] - X[:, 0:2]
            X[:, 0:2] = ref.pos[:, 0:2] + level - tip
            X[:, 7:9] = np.gradient(X[:, 0:2], dt, axis=0)
        drag = rotor_drag_equal(X[:, 3:7], X[:, 7:10], np.linalg.norm(f, axis=1), p)
    return X


def reference_inputs(xref: np.ndarray, p: np.ndarray, dt: float) -> np.ndarray:
    """Motor commands (T, 4) that produce the reference's acceleration and angular acceleration
    (inverse dynamics through the mixer; contact forces at the reference included)."""
    T = len(xref)
    wdot = np.gradient(xref[:, 10:13], dt, axis=0) if T > 1 else np.zeros((T, 3))
    acc = np.gradient(xref[:, 7:10], dt, axis=0) if T > 1 else np.zeros((T, 3))
    kt, km, arm = p[P.KT], p[P.KM], p[P.ARM]
    mix = np.array(
        [
            [kt, kt, kt, kt],
            [-arm * kt, -arm * kt, arm * kt, arm * kt],
            [-arm * kt, arm * kt, arm * kt, -arm * kt],
            [-km, km, -km, km],
        ]
    )
    J = p[P.JXX : P.JZZ + 1]
    contact = contact_batch(xref, p)
    tip = np.array([p[P.TIPX], p[P.TIPY], p[P.TIPZ]])
    q = xref[:, 3:7]
    zb = np.stack(
        [
            2 * (q[:, 1] * q[:, 3] + q[:, 0] * q[:, 2]),
            2 * (q[:, 2] * q[:, 3] - q[:, 0] * q[:, 1]),
            1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2),
        ],
        axis=1,
    )
    f = p[P.MASS] * (acc + np.array([0.0, 0.0, p[P.GRAV]])) - contact[:, 5:8]
    if p[P.DRAG]:
        f = f - rotor_drag_equal(q, xref[:, 7:10], np.linalg.norm(f, axis=1), p)
    w = xref[:, 10:13]
    f_body = to_body(q, contact[:, 5:8])
    tau = J * wdot + np.cross(w, J * w) - np.cross(tip, f_body)
    wrench = np.column_stack([np.sum(f * zb, axis=1), tau])
    return wrench @ np.linalg.inv(mix).T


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


def build_mpc(
    cfg: Config, horizon: int | None = None
) -> tuple[CondensedMPC, LinearModel, np.ndarray]:
    """The cached MPC for ``cfg``: (mpc, linear model about free hover, packed nonlinear params)."""
    m = cfg.model
    p = P.pack(m)
    x_eq, u_eq = hover(m, z=1.0)
    lin = linearize(P.without_friction(p), x_eq, u_eq, cfg.mpc.dt_s)
    Q, R = cost_matrices(cfg)
    Qf = dlqr(lin.A, lin.B, Q, R)[1] if cfg.mpc.terminal == "lqr" else 10 * Q
    N = horizon or cfg.mpc.horizon
    if N < 2 or N > 500:
        raise UserError(f"horizon must be between 2 and 500 steps, got {N}")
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
    ref: Reference, cfg: Config, mpc: CondensedMPC, lin: LinearModel
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(base state, targets r, affine offsets c, reference input deviations ur), each padded by
    N + 1 rows past the reference's end (holding its last position at rest)."""
    p = P.pack(cfg.model)
    h, N = cfg.mpc.dt_s, mpc.N
    base = lin.x_eq.copy()
    base[0:3] = 0.0
    xref = reference_states(ref, p)
    T = len(ref)
    xpad = np.vstack([xref, np.repeat(xref[-1:], N + 1, axis=0)])
    xpad[T:, 7:13] = 0.0
    xpad[T:, 3:7] = lin.x_eq[3:7]
    r = difference_rows(xpad, base)
    if cfg.mpc.affine_correction:
        nxt = rollout_each(xpad, lin.u_eq, p, h)
        c = difference_rows(nxt, base) - r @ lin.A.T
        ur = reference_inputs(xpad, p, h) - lin.u_eq
    else:
        c = np.zeros_like(r)
        ur = np.zeros((len(r), 4))
    return base, r, c, ur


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
    mpc, lin, p = build_mpc(cfg, horizon)
    h = cfg.mpc.dt_s
    xref = reference_states(ref, p)
    T = len(ref)
    X = np.empty((T, 13))
    U = np.empty((T, 4))
    X[0] = xref[0] if x0 is None else x0
    times = np.empty(T)
    iters = np.empty(T, dtype=int)
    kkt = np.empty(T)
    if cfg.mpc.linearization == "reference":
        _track_ltv(ref, cfg, mpc, p, X, U, times, iters, kkt, progress)
    else:
        base, r, c, ur = prepare_windows(ref, cfg, mpc, lin)
        _track_hover(
            mpc, lin, p, base, r, c, ur, X, U, times, iters, kkt, progress, h, cfg.mpc.substeps
        )
    acc = np.array([state_derivative(X[k], U[k], p)[7:10] for k in range(T)])
    err = np.linalg.norm(X[:, 0:3] - ref.pos, axis=1)
    tip_err = None
    down = ref.pen > 0.5
    if int(p[P.CONTACT]) == 2 and down.any():
        ink = contact_batch(X, p)[:, 0:2] - p[[P.TIPX, P.TIPY]]
        tip_err = float(np.linalg.norm(ink[down] - ref.pos[down, 0:2], axis=1).mean())
    m = cfg.model
    sat = int(np.sum(np.any((U <= m.u_min + 1e-9) | (U >= m.u_max - 1e-9), axis=1)))
    summary = TrackSummary(
        steps=T,
        horizon=mpc.N,
        pos_err_mean_m=float(err.mean()),
        pos_err_max_m=float(err.max()),
        pos_err_mean_after_m=float(err[min(50, T - 1) :].mean()),
        saturated_steps=sat,
        solve_median_s=float(np.median(times)),
        solve_p99_s=float(np.percentile(times, 99)),
        total_s=time.perf_counter() - t_start,
        max_iterations=int(iters.max()),
        max_kkt_residual=float(kkt.max()),
        tip_err_mean_m=tip_err,
    )
    return Trajectory(t=ref.t.copy(), x=X, acc=acc, u=U), replace(summary, note=note)


def _track_hover(mpc, lin, p, base, r, c, ur, X, U, times, iters, kkt, progress, h, ns) -> None:  # type: ignore[no-untyped-def]
    """Receding horizon with the cached hover-linearised condensed QP."""
    N, T = mpc.N, len(X)
    warm = np.zeros(4 * N)
    first = True
    m_ = mpc
    for k in range(T):
        t0 = time.perf_counter()
        if first:
            g = m_.linear_term(
                difference(X[k], base), r[k + 1 : k + 1 + N], c[k : k + N], ur[k : k + N]
            )
            warm = -(m_.Hinv @ g)
            first = False
        dU, status, it, res = mpc_step(
            X[k], base, r[k + 1 : k + 1 + N], c[k : k + N], ur[k : k + N],
            m_.A, m_.B, m_.Q, m_.Qf, m_.R, m_.H, m_.Hinv, m_.lb, m_.ub, warm, m_.tol, m_.max_iter,
        )  # fmt: skip
        times[k] = time.perf_counter() - t0
        if status != OPTIMAL:
            raise SolverError(
                f"QP at step {k} not solved exactly: {STATUS_NAMES[status]} (KKT residual {res:.2e})"
            )
        iters[k], kkt[k] = it, res
        U[k] = lin.u_eq + dU[:4]
        warm[:-4] = dU[4:]
        warm[-4:] = dU[-4:]
        if k + 1 < T:
            X[k + 1] = rk4_steps(X[k], U[k], p, h / ns, ns)
        if progress is not None and (k % 25 == 0 or k == T - 1):
            progress(k + 1, T)


def _track_ltv(ref, cfg, mpc, p, X, U, times, iters, kkt, progress) -> None:  # type: ignore[no-untyped-def]
    """Receding horizon with the model linearised along the reference (see mpc/ltv.py)."""
    from magnasketch.mpc.ltv import ltv_step, reference_model

    N, T, h = mpc.N, len(X), cfg.mpc.dt_s
    xref = reference_states(ref, p)
    xpad = np.vstack([xref, np.repeat(xref[-1:], N + 1, axis=0)])
    xpad[T:, 7:13] = 0.0
    upad = reference_inputs(xpad, p, h)
    ns = cfg.mpc.substeps
    A, B, d = reference_model(xpad, upad, p, h, ns)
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
                A, B, d, mpc.Q, mpc.Qf, mpc.R, k, N, difference(X[k], xpad[k]),
                lo[k : k + N].ravel(), hi[k : k + N].ravel(), mpc.tol, mpc.max_iter,
            )  # fmt: skip
        except np.linalg.LinAlgError:
            raise SolverError(
                f"QP at step {k} is ill-conditioned (the drone has left the reference far behind): "
                "check the reference's speed and acceleration against the preset"
            ) from None
        times[k] = time.perf_counter() - t0
        if status != OPTIMAL:
            raise SolverError(
                f"QP at step {k} not solved exactly: {STATUS_NAMES[status]} (KKT residual {res:.2e})"
            )
        iters[k], kkt[k] = it, res
        U[k] = upad[k] + du[0]
        if k + 1 < T:
            X[k + 1] = rk4_steps(X[k], U[k], p, h / ns, ns)
        if progress is not None and (k % 25 == 0 or k == T - 1):
            progress(k + 1, T)
