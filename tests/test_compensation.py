"""Setpoints learned in the simulator make the stock PID follow the trajectory."""

from __future__ import annotations

import dataclasses

import numpy as np

from magnasketch.compensation import (
    deconvolve,
    end_taper,
    fit_fir,
    flight_setpoints,
    ink_weight,
    lag_steps,
    precompensate,
)
from magnasketch.config import Config, load_config
from magnasketch.drawing import Drawing
from magnasketch.filters import moving_average as smooth
from magnasketch.mpc.tracker import track
from magnasketch.planning.planner import plan


def with_controller(cfg: Config, controller: str) -> Config:
    return dataclasses.replace(cfg, flight=dataclasses.replace(cfg.flight, controller=controller))


def test_fir_fit_and_deconvolution_invert_a_known_lag() -> None:
    rng = np.random.default_rng(0)
    g = np.exp(-np.arange(60) / 12.0)
    g /= g.sum()
    s = smooth(rng.normal(size=(800, 2)), 9)
    y = np.column_stack([np.convolve(s[:, c], g)[:800] for c in range(2)])
    assert np.abs(fit_fir(s, y, 60) - g).max() < 1e-8
    target = smooth(rng.normal(size=(800, 2)), 31)
    ds = deconvolve(target, g, 1e-6)
    back = np.column_stack([np.convolve(ds[:, c], g)[:800] for c in range(2)])
    assert np.abs(back - target)[100:-100].max() < 0.02 * np.abs(target).max()
    assert lag_steps(target, np.vstack([np.zeros((7, 2)), target[:-7]])) == 7


def test_learned_setpoints_cut_the_pid_lag_on_a_short_stroke() -> None:
    cfg = load_config()
    t = np.linspace(0, np.pi, 120)
    d = Drawing(strokes=(np.column_stack([0.05 * np.cos(t), 0.05 * np.sin(t)]),))
    ref = plan(d, cfg).reference
    traj, _ = track(ref, cfg)
    setpoints, report = precompensate(
        traj, with_controller(cfg, "pid"), iterations=4, weight=ref.pen > 0.5
    )
    assert report.controller == "pid"
    assert report.errors_m[0] > 0.005  # the plain PID path lags by many millimetres
    assert min(report.errors_m) < 0.2 * report.errors_m[0]
    assert np.array_equal(setpoints.x, traj.x)  # the intended trajectory is kept
    offset = setpoints.command - traj.pos
    assert np.abs(offset[:, :2]).max() > 0.005  # the setpoints lead the path
    assert np.abs(offset[:, 2]).max() <= 0.02 + 1e-9  # z corrections stay bounded
    # the first setpoint is where the drone is brought and held before streaming: never moved
    assert np.abs(offset[0]).max() < 1e-12 and np.abs(offset[-1]).max() < 1e-12


def test_end_taper_ramps_within_the_holds_and_fft_padding_keeps_the_end_out_of_the_start() -> None:
    pos = np.zeros((300, 3))
    pos[80:220, 0] = np.linspace(0.0, 0.1, 140)
    pos[220:, 0] = 0.1
    w = end_taper(pos, max_ramp=50)
    assert w[0] == 0.0 and w[-1] == 0.0 and np.all(w[50:250] == 1.0)
    assert np.all(np.diff(w[:50]) > 0)
    g = np.exp(-np.arange(40) / 8.0)
    g /= g.sum()
    e = np.zeros((400, 1))
    e[-100:] = 0.05  # a large error at the end only
    ds = deconvolve(e, g, 1e-3)
    assert np.abs(ds[:100]).max() < 1e-6  # nothing wraps around into the start


def test_learning_on_the_stylus_tip_draws_closer_than_learning_on_the_body() -> None:
    """A zig-zag (sharp turns): the optimiser's tip is off the path where it decelerates, and
    learning on the body only reproduces that; learning on the simulated tip takes it out."""
    from scipy.spatial import cKDTree

    from magnasketch.compensation import fly_in_sim
    from magnasketch.results.metrics import densify

    cfg = with_controller(load_config(), "mellinger")
    zig = np.array([[-0.06, -0.02], [-0.03, 0.02], [0.0, -0.02], [0.03, 0.02], [0.06, -0.02]])
    d = Drawing(strokes=(zig,))
    ref = plan(d, cfg).reference
    traj, _ = track(ref, cfg)
    pen = ref.pen > 0.5
    path = cKDTree(densify(zig)[0])
    err = {}
    for name, ink in (("body", None), ("tip", ref.pos)):
        sp, _ = precompensate(traj, cfg, iterations=4, weight=pen, ink=ink)
        _, tip = fly_in_sim(sp, cfg)
        err[name] = path.query(tip[pen])[0]
    assert np.percentile(err["tip"], 95) < 0.7 * np.percentile(err["body"], 95)
    assert err["tip"].mean() < err["body"].mean()


def test_ink_weight_covers_the_smoothed_stroke_end_still_on_the_board() -> None:
    d = Drawing(strokes=(np.array([[-0.05, 0.0], [0.05, 0.0]]),))
    ref = plan(d, load_config()).reference
    w = ink_weight(ref)
    pen = ref.pen > 0.5
    assert (w | ~pen).all()  # every pen-down sample counts
    tail = w & ~pen  # and the lift's first samples, where the stylus is still pressed
    assert tail.any() and (ref.pos[tail, 2] <= 0).all()
    last = np.flatnonzero(pen)[-1]
    moving = np.linalg.norm(ref.vel[last + 1 :, :2], axis=1) > 1e-6
    assert moving[: int(tail.sum())].any()  # the smoothed stroke still moves after the pen flag


def test_flight_setpoints_follow_the_flight_settings() -> None:
    cfg = load_config()
    d = Drawing(strokes=(np.array([[-0.02, 0.0], [0.02, 0.0]]),))
    ref = plan(d, cfg).reference
    traj, _ = track(ref, cfg)
    plain = dataclasses.replace(cfg, flight=dataclasses.replace(cfg.flight, setpoints="trajectory"))
    sp, report = flight_setpoints(traj, ref, plain)
    assert sp is traj and report is None  # sent as optimised, nothing learned
    pid = dataclasses.replace(
        cfg, flight=dataclasses.replace(cfg.flight, controller="pid", compensation_iterations=1)
    )
    calls: list[tuple[int, int]] = []
    sp, report = flight_setpoints(traj, ref, pid, progress=lambda d, t: calls.append((d, t)))
    assert report is not None and report.controller == "pid" and len(report.errors_m) == 2
    assert calls == [(1, 2), (2, 2)] and sp.command is not None
