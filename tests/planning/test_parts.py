"""Splitting a drawing longer than a battery into parts: where the cuts fall, and refusals."""

from __future__ import annotations

import time

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.drawing import Drawing
from magnasketch.errors import UserError
from magnasketch.planning.battery import BatteryModel
from magnasketch.planning.parts import cut_stroke, refuse_early, split_plan


def tiny(sag: float = 0.012, **battery: object):  # noqa: ANN201
    """A battery of well under a minute (the drawing stays short, the test fast)."""
    return load_config("cf21", overrides={"sim": {"battery_sag_Vps": sag}, "battery": battery})


def lines(n: int, length: float = 0.1) -> list[np.ndarray]:
    return [np.array([[-0.15, y], [-0.15 + length, y]]) for y in np.linspace(-0.1, 0.1, n)]


def spiral(turns: float = 8.0) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi * turns, int(200 * turns))
    r = 0.02 + 0.0018 * th
    return np.column_stack([r * np.cos(th), r * np.sin(th)])


def length(strokes: list[np.ndarray] | tuple[np.ndarray, ...]) -> float:
    return float(sum(np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in strokes))


def test_a_drawing_that_fits_is_one_part() -> None:
    cfg = load_config("cf21")
    d = Drawing(tuple(lines(4)))
    pp = split_plan(d, cfg)
    assert len(pp.parts) == 1 and pp.parts[0].drawing is d
    assert pp.parts[0].flight_s < BatteryModel.from_config(cfg).budget_s


def test_cuts_fall_at_stroke_ends_and_every_part_fits_a_battery() -> None:
    cfg = tiny()
    d = Drawing(tuple(lines(14)))
    pp = split_plan(d, cfg)
    assert len(pp.parts) >= 2
    for p in pp.parts:
        assert p.flight_s <= pp.battery.budget_s
        assert p.end[1] == 0.0 and not p.joins_previous  # whole strokes only
    got = [s for p in pp.parts for s in p.drawing.strokes]
    assert len(got) == len(d.strokes)
    for a, b in zip(got, d.strokes, strict=True):
        np.testing.assert_allclose(a, b)
    assert pp.parts[0].start == (0, 0.0) and pp.parts[-1].end == (len(d.strokes), 0.0)
    assert all(a.end == b.start for a, b in zip(pp.parts, pp.parts[1:], strict=False))
    assert "parts, one per battery" in pp.lines()[0] and len(pp.lines()) == len(pp.parts) + 1


def test_a_stroke_longer_than_a_battery_is_cut_inside_and_resumed_on_the_cut() -> None:
    cfg = tiny()
    s = spiral(8.0)
    pp = split_plan(Drawing((s,)), cfg)
    assert len(pp.parts) >= 2
    for a, b in zip(pp.parts, pp.parts[1:], strict=False):
        assert b.joins_previous and b.join_xy is not None
        np.testing.assert_array_equal(a.drawing.strokes[-1][-1], b.drawing.strokes[0][0])
        assert a.flight_s <= pp.battery.budget_s
    assert length([p.drawing.strokes[0] for p in pp.parts]) == pytest.approx(length([s]), rel=1e-9)
    # the parts follow the stroke in order: each resumes farther along it
    arcs = [p.start[1] for p in pp.parts]
    assert arcs == sorted(arcs) and arcs[0] == 0.0


def test_cut_stroke_pieces_share_their_cut_point() -> None:
    s = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1]])
    a, b = cut_stroke(s, 0.0, 0.15), cut_stroke(s, 0.15, 1.0)
    np.testing.assert_allclose(a[-1], [0.1, 0.05])
    np.testing.assert_array_equal(a[-1], b[0])
    np.testing.assert_allclose(b[-1], [0.1, 0.1])


def test_too_many_parts_is_refused_in_one_line() -> None:
    cfg = tiny(max_parts=2)
    with pytest.raises(UserError, match="battery.max_parts = 2") as e:
        split_plan(Drawing(tuple(lines(30))), cfg)
    assert "\n" not in str(e.value)


def test_a_huge_drawing_is_refused_from_its_length_in_milliseconds() -> None:
    cfg = load_config("cf21")
    rng = np.random.default_rng(0)
    strokes = tuple(rng.uniform(-0.15, 0.12, (1, 2)) + np.array([[0, 0], [0.03, 0.02]])
                    for _ in range(10_000))  # fmt: skip
    d = Drawing(strokes)
    t0 = time.perf_counter()
    with pytest.raises(UserError, match="at least .* batteries"):
        refuse_early(d, cfg, BatteryModel.from_config(cfg))
    assert time.perf_counter() - t0 < 0.5
    refuse_early(Drawing(tuple(lines(5))), cfg, BatteryModel.from_config(cfg))  # fits: no error
