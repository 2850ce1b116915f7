"""refine on the in-process simulator: it learns on a drone unlike the model, and its setpoints
never leave the flight volume or the board."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
from refine_helpers import Wrapped, nominal_config, perturbed_config, sim_backends

from magnasketch.board import BoardPose
from magnasketch.flightlog import read_flight_log
from magnasketch.refine import read_draw_output, refine
from magnasketch.refine.measure import sample_flight, tip_body_m, true_tip_error
from magnasketch.trajectory import read_trajectory


def _start(d: Any) -> tuple[float, float]:
    return float(d.setpoints.pos[0, 0]), float(d.setpoints.pos[0, 1])


def test_refine_learns_on_a_drone_weaker_and_slower_than_the_model(folder: Path, model) -> None:  # noqa: ANN001
    cfg = nominal_config()
    d = read_draw_output(folder)
    before = (folder / "setpoints.csv").read_text()
    res = refine(d, cfg, BoardPose(), sim_backends(perturbed_config(cfg), _start(d)), flights=3,
                 model=model, say=lambda s: None)  # fmt: skip
    first, last = res.records[0], res.records[-1]
    assert [r.status for r in res.records] == ["landed"] * 3
    # the estimate-based tip error, what the learning sees
    assert last.tip_error_mean_m < 0.4 * first.tip_error_mean_m, res.records
    assert first.tip_error_mean_m > 1.5e-3  # the weaker, slower drone really is off at first
    # the truth: the simulator's stylus tip and its ink (never seen by the learning)
    truth = []
    for r in (first, last):
        log = read_flight_log(folder / "refine" / f"flight_{r.flight}" / "log.csv")
        s = sample_flight(log, len(d.setpoints), d.setpoints.dt, cfg.flight.hold_s, tip_body_m(cfg))
        truth.append(true_tip_error(s, d.reference)[0])
    assert truth[1] < 0.8 * truth[0], truth
    ink = [r.metrics["aligned_spatial_error_mean_m"] for r in (first, last)]  # type: ignore[index]
    assert ink[1] < ink[0], ink
    # the files: a folder per flight, the summary, the best setpoints written back atomically
    for r in res.records:
        f = folder / "refine" / f"flight_{r.flight}"
        assert {"log.csv", "metrics.json", "setpoints.csv"} <= {p.name for p in f.iterdir()}
        m = json.loads((f / "metrics.json").read_text())
        assert "refine_estimated_tip_error_mean_m" in m
        assert m["contact_strokes"] == 1 and m["contact_observed_share"] > 0.9  # the contact check
    rows = list(csv.DictReader((folder / "refine" / "summary.csv").open()))
    assert [int(r["flight"]) for r in rows] == [1, 2, 3]
    assert float(rows[2]["tip_error_mean_mm"]) < float(rows[0]["tip_error_mean_mm"])
    assert rows[0]["learned"] == "1" and rows[0]["aborted"] == "0"
    assert all(r["contact"].startswith("stylus contact") for r in rows)
    assert res.written and res.best_flight == 3
    assert (folder / "setpoints.before-refine.csv").read_text() == before
    best = read_trajectory(folder / "setpoints.csv")
    flown = read_trajectory(folder / "refine" / "flight_3" / "setpoints.csv")
    assert np.allclose(best.command, flown.command)
    assert np.array_equal(best.x, d.setpoints.x)  # the trajectory itself is kept
    assert not list(folder.glob(".*.tmp"))


class _Recorder(Wrapped):
    """Keeps every full-state position setpoint the flight sends (board frame)."""

    sent: list[np.ndarray] = []

    def send_full_state(self, pos, vel, acc, quat_xyzw, rates_radps) -> None:  # noqa: ANN001
        _Recorder.sent.append(np.array(pos, float))
        self.inner.send_full_state(pos, vel, acc, quat_xyzw, rates_radps)


def test_setpoints_stay_inside_the_volume_and_over_the_board(folder: Path, model) -> None:  # noqa: ANN001
    """A model that believes the stylus draws 4 mm to +x and -y of where the estimate puts it
    asks the learning to shift the whole drawing 4 mm to -x and +y, and a volume and a board that
    just hold draw's setpoints leave it no room: every setpoint sent is still inside."""
    base = nominal_config()
    d = read_draw_output(folder)
    cmd = d.setpoints.command
    assert cmd is not None
    both = np.vstack([cmd, d.setpoints.pos])
    lo, hi = both.min(axis=0), both.max(axis=0)
    fc = dataclasses.replace(base.flight, volume_min_m=(float(lo[0]) - 0.001, -1.0, -0.05),
                             volume_max_m=(float(hi[0]) + 0.001, 1.0, 1.0))  # fmt: skip
    half_h = float(np.abs(both[:, 1]).max()) + 0.001
    cfg = dataclasses.replace(base, flight=fc,
                              board=dataclasses.replace(base.board, height_m=2 * half_h))  # fmt: skip
    off = dataclasses.replace(model, tip_offset_m=model.tip_offset_m + [0.004, -0.004])
    _Recorder.sent = []
    res = refine(d, cfg, BoardPose(), sim_backends(perturbed_config(cfg), _start(d),
                 lambda k, b: _Recorder(b)), flights=3, model=off, say=lambda s: None)  # fmt: skip
    sent = np.array(_Recorder.sent)
    assert len(sent) > 3 * len(cmd)
    assert np.all(sent[:, 0] <= fc.volume_max_m[0] + 1e-9)
    assert np.all(np.abs(sent[:, 1]) <= half_h + 1e-9)
    assert np.all(sent >= np.asarray(fc.volume_min_m) - 1e-9)
    z_floor = min(float(cmd[:, 2].min()), -cfg.planning.preload_m)
    assert sent[:, 2].min() >= z_floor - 1e-9
    # the learning did want to go there: later flights sit on the bounds
    flown = [read_trajectory(folder / "refine" / f"flight_{r.flight}" / "setpoints.csv")
             for r in res.records]  # fmt: skip
    for f in flown[1:]:  # the learned shift was held back at the volume's and the board's edge
        assert np.isclose(f.command[:, 0].min(), fc.volume_min_m[0], atol=1e-5)
        assert np.isclose(f.command[:, 1].max(), half_h, atol=1e-5)
    assert np.abs(flown[-1].command - cmd).max() <= 0.02 + 1e-9  # and never moved more than 2 cm
