"""Calibration against the paper's real flight logs: per-axis temporal mean error within 35 %.

Each log is flown as the paper flew it (``magnasketch.paper.flights.PAPER_FLIGHTS``: its firmware's handover,
its hold height, its one-point board offsets) with the positioning jitter measured from that log.
The z error comes mostly from the positioning error field the one-point offsets leave: random, one
flight's z is 0.5-2x the mean over seeds (benchmarks/calibration.py prints 8-seed means within 35 %),
so three seeds are held to that band. The figure-8 y error is the known remaining gap (~0.72x): see
benchmarks/calibration.py for every log side by side and the findings.
"""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.paper.flights import (
    FLIGHTS,
    PAPER_FLIGHTS,
    flight_config,
    fly_paper_flight,
    real_log,
)

SEEDS = 3


@pytest.mark.parametrize("flight", FLIGHTS, ids=[f.name for f in FLIGHTS])
def test_simulated_paper_flight_matches_its_real_log(paper_dir, flight) -> None:  # noqa: ANN001
    real, _, _ = real_log(paper_dir / flight.log)
    fcfg = flight_config(load_config(), flight, paper_dir)
    sim = np.mean([fly_paper_flight(fcfg, flight, paper_dir, s)[0] for s in range(SEEDS)], axis=0)
    assert sim[:2] == pytest.approx(real[:2], rel=0.35)
    assert 0.5 < sim[2] / real[2] < 2.0


def test_the_paper_setup_is_what_its_scripts_did(paper_dir) -> None:  # noqa: ANN001
    noisy_cfg = flight_config(load_config(), FLIGHTS[1], paper_dir)  # figure-8 no-magnet
    noisy, quiet = noisy_cfg.sim, flight_config(load_config(), FLIGHTS[0], paper_dir).sim
    assert noisy.board_calibration == "origin" and not noisy.pid_reset_on_mode_change
    assert noisy_cfg.paper.hold_height_m == PAPER_FLIGHTS["paper"]["hold_height_m"]
    jn = noisy.lighthouse_jitter_m * np.asarray(noisy.lighthouse_jitter_axes)
    jq = quiet.lighthouse_jitter_m * np.asarray(quiet.lighthouse_jitter_axes)
    assert jn[0] > 3 * jq[0] and jn[2] > 3 * jq[2] and jn[1] < 2 * jq[1]  # x and z noisy, y not


def test_hl_baseline_beats_the_lowlevel_pid_as_on_the_real_drone(paper_dir) -> None:  # noqa: ANN001
    ll, hl = (fly_paper_flight(flight_config(load_config(), f, paper_dir), f, paper_dir, 0)[0]
              for f in (FLIGHTS[0], FLIGHTS[4]))  # fmt: skip
    assert ll[0] > hl[0] and ll[1] > hl[1]
