"""At the noise floor the structured step is zero; a repeatable error stands out of the noise."""

from __future__ import annotations

import numpy as np

from magnasketch.reference import Reference
from magnasketch.refine.learn import regressors, systematic_error
from magnasketch.refine.measure import Tracking


def _ref(n: int = 2000, dt: float = 0.01) -> Reference:
    t = np.arange(n) * dt
    pos = np.column_stack([0.05 * np.sin(t), 0.03 * np.sin(2 * t), np.zeros(n)])
    vel = np.gradient(pos, dt, axis=0)
    return Reference(t=t, pos=pos, vel=vel, acc=np.gradient(vel, dt, axis=0), yaw=np.zeros(n),
                     pen=np.ones(n))  # fmt: skip


def _noise(n: int, sd: float, tau: float, dt: float, rng: np.random.Generator) -> np.ndarray:
    r = np.exp(-dt / tau)
    e = np.zeros((n, 3))
    w = rng.normal(0, sd * np.sqrt(1 - r * r), (n, 3))
    for k in range(1, n):
        e[k] = r * e[k - 1] + w[k]
    return e


def _track(err: np.ndarray) -> Tracking:
    n = len(err)
    return Tracking(y=np.zeros((n, 3)), error=err, tip_error_m=np.zeros(n),
                    inking=np.ones(n, bool), observed=np.ones(n, bool))  # fmt: skip


def test_pure_estimate_noise_gives_no_step_and_a_lag_stands_out() -> None:
    ref, rng = _ref(), np.random.default_rng(3)
    noise = _noise(len(ref.t), 0.001, 0.045, 0.01, rng)
    kept = systematic_error(_track(noise), ref, noise_sd_m=0.001, noise_tau_s=0.045)
    free = systematic_error(_track(noise), ref)
    assert np.abs(kept).max() < 0.3 * np.abs(free).max()  # most of the fit to noise is dropped
    lag = noise.copy()
    lag[:, 0:2] += 0.02 * ref.vel[:, 0:2]  # a 20 ms lag behind the reference
    got = systematic_error(_track(lag), ref, noise_sd_m=0.001, noise_tau_s=0.045)
    assert np.sqrt(np.mean((got - 0.02 * ref.vel[:, 0:2]) ** 2)) < 0.2 * np.sqrt(
        np.mean((0.02 * ref.vel[:, 0:2]) ** 2))  # fmt: skip
    assert len(regressors(ref)) == 2


def test_refine_stops_when_nothing_stands_out_of_the_noise(folder, model) -> None:  # noqa: ANN001
    """On the drone the model describes, with the configured positioning noise, the first
    flight leaves nothing to learn: refine stops after it and keeps draw's setpoints."""
    from refine_helpers import nominal_config, sim_backends

    from magnasketch.board import BoardPose
    from magnasketch.config import override
    from magnasketch.refine import read_draw_output, refine

    cfg = nominal_config()
    noisy = override(cfg, {"sim": {"noise": "lighthouse"}})
    d = read_draw_output(folder)
    start = float(d.setpoints.pos[0, 0]), float(d.setpoints.pos[0, 1])
    said: list[str] = []
    res = refine(d, noisy, BoardPose(), sim_backends(noisy, start), flights=3, model=model,
                 say=said.append)  # fmt: skip
    assert len(res.records) == 1 and res.records[0].status == "landed"
    assert res.stopped.startswith("stopped after flight 1: nothing left to learn")
    assert not res.written  # draw's setpoints stay
