"""The learning model: how the stylus responds to a change of the setpoints, from the simulator.

The closed loop (onboard controller, drone, stylus contact) is identified as in
:mod:`magnasketch.compensation`, a lifted linear model: a finite impulse response from a change of
the position setpoints to the change of the measured signal (the tip on the ink samples, the body
elsewhere; :func:`magnasketch.refine.measure.tracking`), one shared by x and y and one for z
(:func:`magnasketch.refine.signals.fit_fir_smooth`: least squares with a smooth, decaying prior). It comes from two flights of the built-in simulator
without sensor noise, with the user's configuration (e.g. the ``drone.toml`` that ``identify``
writes): the setpoints as they are, then with a small smooth probe added. Both are measured the
way a real flight is, from the estimate and attitude, so the model maps setpoints to what the
learning sees. The first flight also gives what the estimate cannot see: the simulator's true tip
minus the estimated one (the stylus arm's deflection by friction, the estimator's lag), per
sample; the learning aims the estimated tip at the ink plus that offset.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from magnasketch.compensation import end_taper
from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.filters import moving_average
from magnasketch.flightlog import FLIGHTLOG_HEADER, FlightLog
from magnasketch.reference import Reference
from magnasketch.refine.folder import with_command
from magnasketch.refine.measure import SampledFlight, sample_flight, tip_body_m, tracking
from magnasketch.refine.signals import fit_fir_smooth, lowpass_zero_phase
from magnasketch.trajectory import Trajectory


@dataclass(frozen=True)
class ClosedLoopModel:
    """``g_xy``, ``g_z`` (taps,): impulse responses, setpoint change -> measured change, per
    sample (dt of the trajectory; ``g_z`` scaled to unit gain, as off the board); ``tip_offset_m`` (N, 2): true tip - estimated tip in the
    simulator (m, board frame); ``source``: where it came from."""

    g_xy: np.ndarray
    g_z: np.ndarray
    tip_offset_m: np.ndarray
    source: str

    def delayed(self, steps: int) -> ClosedLoopModel:
        """The same model with its responses ``steps`` samples later (>= 0)."""
        pad = np.zeros(max(0, int(steps)))
        return dataclasses.replace(
            self, g_xy=np.r_[pad, self.g_xy][: len(self.g_xy)],
            g_z=np.r_[pad, self.g_z][: len(self.g_z)], source=f"{self.source}, +{steps} steps",
        )  # fmt: skip


class _Rows:
    """A flight-log writer that keeps every row in memory."""

    def __init__(self) -> None:
        self.rows: list[list[float]] = []

    def write(self, row: list[float]) -> None:
        """Keep ``row`` (at the log file's precision, as a flight read back would be)."""
        self.rows.append([float(f"{v:.7g}") for v in row])

    def close(self) -> None:
        """Nothing to close."""


def fly_sampled_in_sim(traj: Trajectory, cfg: Config, tip_m: np.ndarray) -> SampledFlight:
    """Fly ``traj`` in the built-in simulator without sensor noise (``cfg``, board at the
    origin) and measure it as a real flight (:func:`sample_flight`)."""
    from magnasketch.board import BoardPose
    from magnasketch.flight.run import make_backend
    from magnasketch.flight.sequence import FlightSequence

    quiet = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, noise="none"))
    start = (float(traj.pos[0, 0]), float(traj.pos[0, 1]))
    backend = make_backend("sim://", quiet, BoardPose(), seed=0, start_xy=start)
    rows = _Rows()
    result = FlightSequence(backend, traj, quiet, None, log_writer=rows).run()
    if result.status != "landed":
        raise UserError(
            f"the simulator could not fly these setpoints ({result.reason or result.status}): "
            "check the configuration against the drawing's"
        )
    log = FlightLog(np.array(rows.rows, float).reshape(-1, len(FLIGHTLOG_HEADER)))
    return sample_flight(log, len(traj), traj.dt, quiet.flight.hold_s, tip_m)


def probe_signal(traj: Trajectory, amplitude_m: float, seed: int = 0,
                 band_hz: float = 4.0) -> np.ndarray:  # fmt: skip
    """A smooth random setpoint change (N, 3; m): white noise low-passed at ``band_hz`` (a
    Butterworth filter: no frequency below it left out, as a moving average's nulls would),
    ``amplitude_m`` at most in x and y, half in z, zero at the ends (where the drone is held)."""
    rng = np.random.default_rng(seed)
    p = lowpass_zero_phase(rng.normal(size=(len(traj), 3)), traj.dt, band_hz)
    p *= amplitude_m / max(float(np.abs(p).max()), 1e-12)
    p[:, 2] *= 0.5
    return p * end_taper(traj.pos)[:, None]


def identify_in_sim(traj: Trajectory, ref: Reference, cfg: Config, *, probe_m: float = 0.0015,
                    taps: int = 200,
                    say: Callable[[str], None] | None = None) -> ClosedLoopModel:  # fmt: skip
    """The model for ``traj`` (with its setpoints) and ``ref``, from two simulated flights with
    ``cfg`` (see the module doc). ``say(line)``: progress lines."""
    tip_m = tip_body_m(cfg)
    if say:
        say("learning model: flying the setpoints twice in the simulator (noise-free)")
    base = fly_sampled_in_sim(traj, cfg, tip_m)
    if not base.observed.any():
        raise UserError("the simulated flight logged no drawing: check the configuration")
    offset = np.where(np.isfinite(base.true_tip), base.true_tip - base.tip[:, 0:2], 0.0)
    offset = moving_average(np.nan_to_num(offset), 5)
    assert traj.command is not None
    ds = probe_signal(traj, probe_m)
    probed = fly_sampled_in_sim(with_command(traj, traj.command + ds), cfg, tip_m)
    y0 = tracking(base, traj, ref, offset).y
    y1 = tracking(probed, traj, ref, offset).y
    dy = y1 - y0
    both = base.observed & probed.observed
    dy[~both] = 0.0
    n_taps = min(taps, max(10, len(traj) // 2))
    g_xy = fit_fir_smooth(ds[:, 0:2], dy[:, 0:2], n_taps)
    g_z = fit_fir_smooth(ds[:, 2:3], dy[:, 2:3], n_taps)
    # in contact the height barely follows its setpoint (the arm gives), which the fit averages
    # in; the height errors the learning acts on are those off the board (lifts, touch-downs,
    # a drone floating above it), where it follows in full: keep the shape, at unit gain
    if g_z.sum() > 0.05:
        g_z = g_z / g_z.sum()
    return ClosedLoopModel(g_xy, g_z, offset, f"simulator ({cfg.flight.controller})")
