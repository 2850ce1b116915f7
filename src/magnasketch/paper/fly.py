"""Fly a trajectory or waypoints the paper's way on the in-process virtual Crazyflie.

The flight sequence's ``paper`` profile (its MPC output streamed as full-state setpoints) and
``paper-hl`` profile (its high-level baseline, one go_to per waypoint), see
:mod:`magnasketch.flight.paper_profile`. Writes ``log.csv``, ``ink.png`` and ``metrics.json``;
the drawing rows' ``sp_*`` columns give the paper's temporal error. Board frame.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.config import Config, override
from magnasketch.fileio import atomic_write_text
from magnasketch.flight.paper_profile import paper_duration
from magnasketch.flight.run import json_default
from magnasketch.flight.sequence import FlightSequence
from magnasketch.flight.simbackend import SimBackend, make_vehicle
from magnasketch.flightlog import read_flight_log
from magnasketch.reference import Reference
from magnasketch.results.metrics import compute_metrics, strokes_from_trajectory
from magnasketch.trajectory import Trajectory

Progress = Callable[[float, float], None]
INK_MARGIN_M = 0.03
PAPER_FIRMWARE: dict[str, object] = {
    "pid_reset_on_mode_change": False,  # firmware 2024.x: no PID reset at the HL -> LL handover
}
"""``sim`` settings of the firmware the paper flew (Dec 2024, firmware <= 2024.10) where it differs
from the simulator's default (2026.08)."""
FIRMWARE_LABELS = {"paper": "firmware 2024.x (as the paper flew)", "ours": "firmware 2026.08"}


def on_paper_firmware(cfg: Config) -> Config:
    """``cfg`` with the virtual drone running the firmware the paper flew (:data:`PAPER_FIRMWARE`)."""
    return override(cfg, {"sim": PAPER_FIRMWARE}, "the paper's firmware")


@dataclass
class RunResult:
    """What a simulated run produced."""

    status: str
    metrics: dict[str, object]
    log_path: Path
    ink_path: Path
    metrics_path: Path


def waypoint_trajectory(ref: Reference) -> Trajectory:
    """The waypoints of ``ref`` as a trajectory at rest (what ``paper-hl`` flies through)."""
    n = len(ref.pos)
    x = np.zeros((n, 13))
    x[:, 0:3] = ref.pos
    x[:, 3] = 1.0
    return Trajectory(t=np.asarray(ref.t, float), x=x, acc=np.zeros((n, 3)), u=np.zeros((n, 4)))


def ink_extent(cfg: Config, xy: np.ndarray) -> tuple[float, float, float, float]:
    """The board, grown to hold ``xy`` (m) with a margin: the area the virtual board inks."""
    b, m = cfg.board, INK_MARGIN_M
    return (
        min(-b.width_m / 2, float(xy[:, 0].min()) - m),
        max(b.width_m / 2, float(xy[:, 0].max()) + m),
        min(-b.height_m / 2, float(xy[:, 1].min()) - m),
        max(b.height_m / 2, float(xy[:, 1].max()) + m),
    )


def fly_paper(
    cfg: Config,
    flown: Trajectory | Reference,
    out_dir: str | Path,
    *,
    controller: str | None = None,
    noise: str = "lighthouse",
    seed: int = 0,
    strokes: list[np.ndarray] | None = None,
    progress: Progress | None = None,
    vehicle_kwargs: dict[str, object] | None = None,
) -> RunResult:
    """Fly a trajectory (profile ``paper``) or a reference's waypoints (``paper-hl``) on a new
    virtual drone standing under the first point; write the run folder. ``controller``: the
    onboard controller (default ``paper.controller``)."""
    hl = isinstance(flown, Reference)
    traj = waypoint_trajectory(flown) if hl else flown
    profile = "paper-hl" if hl else "paper"
    controller = controller or cfg.paper.controller
    vehicle = make_vehicle(
        cfg, seed=seed, controller=controller, noise=noise,
        start_xy=(traj.pos[0, 0], traj.pos[0, 1]), ink_extent=ink_extent(cfg, traj.pos),
        **(vehicle_kwargs or {}),
    )  # fmt: skip
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    total = paper_duration(profile, cfg, traj.pos)
    tick = None if progress is None else (lambda t: progress(t, total))
    FlightSequence(SimBackend(vehicle), traj, cfg, out / "log.csv", controller=controller,
                   profile=profile, progress=tick).run()  # fmt: skip
    ink = out / "ink.png"
    vehicle.board.render_png(ink)
    if strokes is None:
        strokes = strokes_from_trajectory(traj.pos)
    metrics = compute_metrics(read_flight_log(out / "log.csv"), strokes, status=vehicle.status)
    metrics["controller"] = controller
    metrics["max_normal_force_N"] = vehicle.max_normal_N
    mpath = out / "metrics.json"
    atomic_write_text(mpath, json.dumps(metrics, indent=2, default=json_default) + "\n")
    return RunResult(vehicle.status, metrics, out / "log.csv", ink, mpath)
