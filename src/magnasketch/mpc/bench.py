"""Side-by-side MPC solver benchmark on one trajectory, in one process (ratios, not absolutes).

Every method solves the same QP at the same states (those of our receding-horizon run): the paper's
approach (a cvxpy problem rebuilt every step, ECOS, else Clarabel), cvxpy built once with parameters
(Clarabel), OSQP set up once with warm start (eps 1e-6), and ours. Slow methods run on a subsample of
steps and their whole-trajectory time is extrapolated from the per-solve median (marked "est").
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from magnasketch.config import Config
from magnasketch.model.errorstate import difference
from magnasketch.mpc.condensed import CondensedMPC
from magnasketch.mpc.tracker import build_mpc, consistent, prepare_windows, track
from magnasketch.reference import Reference


@dataclass
class MethodResult:
    """Timings (s) and accuracy of one method."""

    name: str
    solves: int
    median_s: float
    p99_s: float
    trajectory_s: float
    estimated: bool
    max_du_error: float
    not_optimal: int = 0


def _paper_cvxpy(mpc: CondensedMPC, dx0, r, c, ur, solver: str) -> np.ndarray:  # type: ignore[no-untyped-def]
    import cvxpy as cp

    n, m, N = mpc.A.shape[0], mpc.B.shape[1], mpc.N
    X = cp.Variable((n, N + 1))
    U = cp.Variable((m, N))
    cost = 0
    cons = [X[:, 0] == dx0]
    for k in range(N):
        cons += [X[:, k + 1] == mpc.A @ X[:, k] + mpc.B @ U[:, k] + c[k]]
        cons += [U[:, k] >= mpc.du_min, U[:, k] <= mpc.du_max]
        W = mpc.Qf if k == N - 1 else mpc.Q
        cost += cp.quad_form(X[:, k + 1] - r[k], W) + cp.quad_form(U[:, k] - ur[k], mpc.R)
    prob = cp.Problem(cp.Minimize(cost), cons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ECOS: "solution may be inaccurate"; counted instead
        prob.solve(solver=solver)
    return np.asarray(U.value).T, str(prob.status)


class _CvxpyParam:
    def __init__(self, mpc: CondensedMPC) -> None:
        import cvxpy as cp

        self.cp = cp
        n, m, N = mpc.A.shape[0], mpc.B.shape[1], mpc.N
        self.x0 = cp.Parameter(n)
        self.r = cp.Parameter((N, n))
        self.c = cp.Parameter((N, n))
        self.ur = cp.Parameter((N, m))
        X = cp.Variable((N + 1, n))
        self.U = cp.Variable((N, m))
        cons = [X[0] == self.x0]
        cost = 0
        for k in range(N):
            cons += [X[k + 1] == mpc.A @ X[k] + mpc.B @ self.U[k] + self.c[k]]
            cons += [self.U[k] >= mpc.du_min, self.U[k] <= mpc.du_max]
            W = mpc.Qf if k == N - 1 else mpc.Q
            cost += cp.quad_form(X[k + 1] - self.r[k], W) + cp.quad_form(
                self.U[k] - self.ur[k], mpc.R
            )
        self.prob = cp.Problem(cp.Minimize(cost), cons)

    def solve(self, dx0, r, c, ur) -> np.ndarray:  # type: ignore[no-untyped-def]
        self.x0.value, self.r.value, self.c.value, self.ur.value = dx0, r, c, ur
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # cvxpy: quad_form of a parameter difference is not DPP
            self.prob.solve(solver="CLARABEL")
        return np.asarray(self.U.value)


class _Osqp:
    """The sparse (non-condensed) MPC QP in OSQP, set up once; x0, r, c, ur update q and bounds."""

    def __init__(self, mpc: CondensedMPC) -> None:
        import osqp

        A, B, N = mpc.A, mpc.B, mpc.N
        n, m = A.shape[0], B.shape[1]
        self.n, self.m, self.N = n, m, N
        Qs = [mpc.Q] * (N - 1) + [mpc.Qf]
        P = sp.block_diag(
            [sp.csc_matrix((n, n))] + [sp.csc_matrix(q) for q in Qs] + [sp.csc_matrix(mpc.R)] * N,
            format="csc",
        )
        Ax = sp.kron(sp.eye(N + 1), -sp.eye(n)) + sp.kron(sp.eye(N + 1, k=-1), sp.csc_matrix(A))
        Bu = sp.kron(sp.vstack([sp.csc_matrix((1, N)), sp.eye(N)]), sp.csc_matrix(B))
        Aeq = sp.hstack([Ax, Bu])
        Aineq = sp.hstack([sp.csc_matrix((N * m, (N + 1) * n)), sp.eye(N * m)])
        self.Acon = sp.vstack([Aeq, Aineq], format="csc")
        self.lu_in = (np.tile(mpc.du_min, N), np.tile(mpc.du_max, N))
        self.Qs, self.R = Qs, mpc.R
        self.solver = osqp.OSQP()
        q, lo, hi = self._vectors(np.zeros(n), np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, m)))
        self.solver.setup(
            P,
            q,
            self.Acon,
            lo,
            hi,
            eps_abs=1e-6,
            eps_rel=1e-6,
            warm_start=True,
            verbose=False,
            polish=True,
        )

    def _vectors(self, dx0, r, c, ur):  # type: ignore[no-untyped-def]
        qx = np.concatenate(
            [np.zeros(self.n)] + [-(W @ rk) for W, rk in zip(self.Qs, r, strict=True)]
        )
        qu = np.concatenate([-(self.R @ u) for u in ur])
        beq = np.concatenate([-dx0] + [-ck for ck in c])
        lo = np.concatenate([beq, self.lu_in[0]])
        hi = np.concatenate([beq, self.lu_in[1]])
        return np.concatenate([qx, qu]), lo, hi

    def solve(self, dx0, r, c, ur) -> np.ndarray:  # type: ignore[no-untyped-def]
        q, lo, hi = self._vectors(dx0, r, c, ur)
        self.solver.update(q=q, l=lo, u=hi)
        res = self.solver.solve()
        return res.x[(self.N + 1) * self.n :].reshape(self.N, self.m)


def _exact(mpc: CondensedMPC, g: np.ndarray) -> np.ndarray:
    import cvxpy as cp

    u = cp.Variable(len(g))
    prob = cp.Problem(
        cp.Minimize(0.5 * cp.quad_form(u, cp.psd_wrap(mpc.H)) + g @ u), [u >= mpc.lb, u <= mpc.ub]
    )
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return np.asarray(u.value).reshape(mpc.N, -1)


def run_benchmark(
    ref: Reference, cfg: Config, horizon: int, paper_steps: int = 8, param_steps: int = 40
) -> list[MethodResult]:
    """Run all methods on ``ref`` with horizon ``horizon``; see the module docstring."""
    import cvxpy as cp

    ref, _ = consistent(ref)
    ltv_cfg = cfg
    cfg = dataclasses.replace(cfg, mpc=dataclasses.replace(cfg.mpc, linearization="hover"))
    track(ref, cfg, horizon=horizon)  # warm-up: numba loads its compiled code once per process
    t0 = time.perf_counter()
    traj, summary = track(ref, cfg, horizon=horizon)
    ours_total = time.perf_counter() - t0
    track(ref, ltv_cfg, horizon=horizon)
    t0 = time.perf_counter()
    _, ltv_summary = track(ref, ltv_cfg, horizon=horizon)
    ltv_total = time.perf_counter() - t0
    laps = repeated(ref, LAPS)  # back to back: the motors reach their bounds between laps
    t0 = time.perf_counter()
    _, laps_summary = track(laps, ltv_cfg, horizon=horizon)
    laps_total = time.perf_counter() - t0
    mpc, lin, _ = build_mpc(cfg, horizon)
    base, r, c, ur = prepare_windows(ref, cfg, mpc, lin)
    T = len(ref)
    states = traj.x

    def window(k: int):  # type: ignore[no-untyped-def]
        return (
            difference(states[k], base),
            r[k + 1 : k + 1 + horizon],
            c[k : k + horizon],
            ur[k : k + horizon],
        )

    rng = np.random.default_rng(0)
    sub = np.sort(rng.choice(T, size=min(param_steps, T), replace=False))
    exact = {int(k): _exact(mpc, mpc.linear_term(*window(k))) for k in sub}
    results: list[MethodResult] = []

    def record(name: str, fn, steps, estimated: bool) -> None:  # type: ignore[no-untyped-def]
        times, errs = [], []
        for k in steps:
            args = window(int(k))
            t = time.perf_counter()
            du = fn(*args)
            times.append(time.perf_counter() - t)
            if int(k) in exact:
                errs.append(float(np.abs(du[0] - exact[int(k)][0]).max()))
        ts = np.array(times)
        results.append(
            MethodResult(name, len(ts), float(np.median(ts)), float(np.percentile(ts, 99)),
                         float(np.median(ts)) * T if estimated else float(ts.sum()), estimated,
                         max(errs) if errs else float("nan"))
        )  # fmt: skip

    solver = "ECOS" if "ECOS" in cp.installed_solvers() else "CLARABEL"
    not_optimal = 0

    def paper(*a):  # type: ignore[no-untyped-def]
        nonlocal not_optimal
        du, status = _paper_cvxpy(mpc, *a, solver=solver)
        not_optimal += status != "optimal"
        return du

    record(f"paper: cvxpy rebuilt each step + {solver}", paper, sub[:paper_steps], True)
    results[-1].not_optimal = not_optimal
    param = _CvxpyParam(mpc)
    record("cvxpy with parameters + Clarabel", param.solve, sub, True)
    osq = _Osqp(mpc)
    record("OSQP set up once, warm start, eps 1e-6", osq.solve, range(T), False)

    def ours(dx0, rr, cc, uu):  # type: ignore[no-untyped-def]
        return mpc.solve(dx0, rr, cc, ur=uu)[0]

    record("ours, hover linearisation: condensed + exact active set, per QP", ours, range(T),
           False)  # fmt: skip
    results.append(
        MethodResult(
            "ours, hover linearisation: whole optimize incl. build + rollout",
            T,
            summary.solve_median_s,
            summary.solve_p99_s,
            ours_total,
            False,
            results[-1].max_du_error,
        )
    )
    # what `optimize` runs by default first: its QPs are its own (linearised along the reference),
    # so its exactness is the solver's KKT check, not a comparison with the hover QPs
    default = MethodResult("ours, default: linearised along the reference, whole optimize", T,
                           ltv_summary.solve_median_s, ltv_summary.solve_p99_s, ltv_total, False,
                           float("nan"))  # fmt: skip
    bounded = MethodResult(
        f"ours, default, {LAPS} laps, {laps_summary.saturated_steps} steps at a motor bound: per lap",
        len(laps), laps_summary.solve_median_s, laps_summary.solve_p99_s, laps_total / LAPS, False,
        float("nan"),
    )  # fmt: skip
    return [*results[:3], default, bounded, *results[3:]]


LAPS = 3
"""Laps of the reference flown back to back in the bound-active case."""


def repeated(ref: Reference, times: int) -> Reference:
    """``ref`` ``times`` times back to back (time continued at its dt)."""
    T = len(ref)
    parts = {}
    for f in dataclasses.fields(ref):
        v = getattr(ref, f.name)
        if f.name == "t":
            v = ref.t[0] + np.arange(times * T) * ref.dt
        elif isinstance(v, np.ndarray) and v.shape[:1] == (T,):
            v = np.concatenate([v] * times)
        parts[f.name] = v
    return Reference(**parts)


def format_results(results: list[MethodResult], horizon: int, steps: int) -> str:
    """A table with speed-ups against the paper's approach."""
    paper = results[0].trajectory_s
    lines = [
        f"horizon N = {horizon}, {steps} steps",
        f"{'method':62s} {'median ms':>10s} {'p99 ms':>9s} {'trajectory s':>13s} {'speed-up':>9s} {'max |du - exact|':>17s}",
    ]
    for r in results:
        est = " est" if r.estimated else "    "
        lines.append(
            f"{r.name:62s} {r.median_s * 1e3:10.3f} {r.p99_s * 1e3:9.3f} {r.trajectory_s:9.3f}{est} {paper / r.trajectory_s:8.0f}x {r.max_du_error:17.2e}"
        )
    if results[0].not_optimal:
        lines.append(
            f"(the paper's approach: {results[0].not_optimal} of {results[0].solves} solves not 'optimal', e.g. ECOS 'optimal_inaccurate')"
        )
    return "\n".join(lines)
