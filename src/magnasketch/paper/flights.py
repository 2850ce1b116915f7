"""The paper's real flights replayed on the simulator: its six flight logs, how it flew them, and
the simulated per-axis temporal error of each (the calibration of ``benchmarks/calibration.py``).

Every setting in :data:`PAPER_FLIGHTS` comes from the paper's released scripts or the firmware it
ran (see the script's Findings); each log is flown with the positioning jitter measured from that
log (:func:`magnasketch.sim.noisefit.fit_jitter`). Log frame and board frame differ by the paper's
board offset only; errors are estimate - commanded, m.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.config import Config, override
from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.paper.fly import PAPER_FIRMWARE, fly_paper
from magnasketch.reference import Reference, read_reference
from magnasketch.sim.noisefit import fit_jitter
from magnasketch.trajectory import read_trajectory

PAPER_FLIGHTS: dict[str, dict[str, object]] = {
    "sim": {
        **PAPER_FIRMWARE,
        "board_calibration": "origin",  # its x/y/z offsets, "measured before run" at the origin
        # the slow lateral disturbance its logs show (docs/calibration.md, distance to the path);
        # not yet a default: our drawing does not withstand it (docs/accuracy.md)
        "attitude_error_deg": 0.5,
        "lighthouse_flight_offset_m": (0.0, 0.0, 0.0),  # its offsets: measured right before each run
    },
    "paper": {
        "hold_height_m": 0.018,  # its scripts hold at (and the HL baseline approaches) +18 mm
        "goto_speed_mps": 0.075,  # its go_to(..., velocity=0.075) to the start
    },
}
"""``sim`` and ``paper`` settings in which the paper's flights differed from the defaults."""


@dataclass(frozen=True)
class PaperFlight:
    """One real log: ``kind`` "ll" (MPC output streamed to the PID) or "hl" (one go_to per
    waypoint); ``source`` the input file (None: the waypoints were not released, the logged
    references are flown); ``takeoff_m`` / ``goto_mps`` the scripts' take-off height above the
    board and the speed giving cflib's go_to duration (for :func:`paper_approach`)."""

    name: str
    kind: str
    source: str | None
    log: str
    takeoff_m: float
    goto_mps: float


FLIGHTS = (
    PaperFlight("figure-8 LL magnet", "ll", "mpc_outputs/output_fig8FD_4board_MAGNET.csv",
                "flight_logs/ll_commander/figure8_magnet.csv", 0.458, 0.0481),
    PaperFlight("figure-8 LL no-magnet", "ll", "mpc_outputs/output_fig8FD_4board.csv",
                "flight_logs/ll_commander/figure8_no_magnet.csv", 0.480, 0.0495),
    PaperFlight("circle LL magnet", "ll", "mpc_outputs/output_circleFD_4board_MAGNET.csv",
                "flight_logs/ll_commander/circle_magnet.csv", 0.458, 0.0483),
    PaperFlight("circle LL no-magnet", "ll", "mpc_outputs/output_circleFD_4board.csv",
                "flight_logs/ll_commander/circle_no_magnet.csv", 0.458, 0.0483),
    PaperFlight("figure-8 HL", "hl", "waypoints/hl_f8_FD_newstart.csv",
                "flight_logs/hl_commander/results_f8.csv", 0.458, 0.0399),
    PaperFlight("circle HL", "hl", None, "flight_logs/hl_commander/circle_results.csv",
                0.475, 0.0501),
)  # fmt: skip


def paper_approach(flight: PaperFlight) -> dict[str, float]:
    """The scripts' take-off and approach as cflib runs them (PositionHlCommander with
    default_height 0.25 and take_off(velocity=0.5): 0.5 s to z = 0.25 in the Lighthouse frame,
    ~0.46 m above a board at -0.208; then go_to(start + 18 mm, velocity=0.075) at once, its
    duration from cflib's remembered (0, 0, 0.25))."""
    return {"takeoff_height_m": flight.takeoff_m, "takeoff_duration_s": 0.5,
            "settle_s": 0.0, "goto_speed_mps": flight.goto_mps}  # fmt: skip


def real_log(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean |error| per axis (m), estimates (N, 3), references (N, 3)) of a real log."""
    d = np.genfromtxt(path, delimiter=",", names=True)
    a = np.column_stack([d[n] for n in d.dtype.names])
    return np.abs(a[:, 3:6]).mean(axis=0), a[:, 0:3], a[:, 0:3] - a[:, 3:6]


def spatial_mean(est: np.ndarray, ref: np.ndarray) -> float:
    """Mean xy distance from each estimate to the reference polyline (m)."""
    from scipy.spatial import cKDTree

    from magnasketch.results.metrics import densify

    pts, _ = densify(ref[:, :2], 0.0002)
    return float(cKDTree(pts).query(est[:, :2])[0].mean())


def reference_from_points(pts: np.ndarray) -> Reference:
    """A Reference through ``pts`` (board frame), 0.01 s apart (only positions are used)."""
    n = len(pts)
    z = np.zeros((n, 3))
    return Reference(np.arange(n) * 0.01, pts, z, z, np.zeros(n), np.ones(n))


def flight_config(cfg: Config, flight: PaperFlight, paper_dir: Path, approach: bool = False,
                  mine: dict[str, dict[str, object]] | None = None) -> Config:  # fmt: skip
    """``cfg`` as the paper flew ``flight``: :data:`PAPER_FLIGHTS`, the jitter measured from its
    log, with ``approach`` its scripts' take-off (:func:`paper_approach`), then an experiment's
    settings ``mine`` ({section: {name: value}}, which win over all of these)."""
    _, est, _ = real_log(paper_dir / flight.log)
    sim = {**PAPER_FLIGHTS["sim"], **fit_jitter(est)}
    paper = {**PAPER_FLIGHTS["paper"], **(paper_approach(flight) if approach else {})}
    cfg = override(cfg, {"sim": sim, "paper": paper}, f"the paper's {flight.name} flight")
    return override(cfg, mine, "the experiment") if mine else cfg


def fly_paper_flight(fcfg: Config, flight: PaperFlight, paper_dir: Path,
                     seed: int) -> tuple[np.ndarray, float]:  # fmt: skip
    """Fly ``flight`` on the simulator with ``fcfg`` (its :func:`flight_config`, built once for
    all seeds): (mean |estimate - commanded| per axis (3,), m; mean distance of the drawing-phase
    estimates to the commanded path, m)."""
    with tempfile.TemporaryDirectory() as tmp:
        if flight.kind == "ll":
            assert flight.source is not None
            res = fly_paper(fcfg, read_trajectory(paper_dir / flight.source), tmp, seed=seed)
        else:
            if flight.source is not None:
                ref = read_reference(paper_dir / flight.source)
            else:  # waypoints not released: the logged references, moved to the board
                _, _, refs = real_log(paper_dir / flight.log)
                ref = reference_from_points(refs - refs[0])
            res = fly_paper(fcfg, ref, tmp, seed=seed)
        log = read_flight_log(Path(tmp) / "log.csv")
    draw = log.col("mode") == MODES.index("draw")
    spat = spatial_mean(log.cols("est_x", "est_y")[draw], log.cols("sp_x", "sp_y")[draw])
    te = res.metrics["temporal_error_mean_m"]
    assert isinstance(te, dict)
    return np.array([te["x"], te["y"], te["z"]], float), spat
