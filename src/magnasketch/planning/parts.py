"""A drawing longer than a battery, split into parts that each fly on one battery.

A part is flown like any drawing: take off from the parking spot (``battery.parking_xy_m``, off
the board), fly to its first point, draw, lift, fly back and land; the battery is swapped there.
Its motor time is its planned reference plus that overhead (:func:`overhead_s`), and must fit
:attr:`BatteryModel.budget_s`. Cuts fall at stroke ends; only a stroke that does not fit a battery
on its own is cut inside, and the next part then starts with a touch-down exactly on the cut point,
so the ink joins. Positions along the drawing are (stroke index, arc length in m from that stroke's
start), board frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from magnasketch.config import Config
from magnasketch.drawing import Drawing
from magnasketch.errors import UserError
from magnasketch.planning.battery import BatteryModel

SNAP_M = 0.002
"""A cut this close to a stroke's end moves to the end (no crumbs of stroke)."""
SLACK_S = 3.0
"""Extra seconds counted per part for the hand-overs between the flight's phases."""


@dataclass(frozen=True)
class Part:
    """One battery's share: its strokes, where it starts and ends in the whole drawing, times (s)."""

    index: int
    drawing: Drawing
    start: tuple[int, float]
    end: tuple[int, float]
    plan_s: float
    flight_s: float
    joins_previous: bool = False
    """True when it resumes inside a stroke the previous part left (its first point is the join)"""

    @property
    def join_xy(self) -> tuple[float, float] | None:
        """Where its ink must meet the previous part's (board frame, m), if inside a stroke."""
        if not self.joins_previous:
            return None
        p = self.drawing.strokes[0][0]
        return (float(p[0]), float(p[1]))


@dataclass
class PartPlan:
    """The parts of a drawing, with the battery they were sized for."""

    parts: list[Part]
    battery: BatteryModel
    total_s: float = field(default=0.0)

    def lines(self) -> list[str]:
        """What ``draw`` prints before it starts."""
        n, b = len(self.parts), self.battery
        head = (f"battery: {self.total_s / 60:.1f} min of flight, more than one battery "
                f"({b.budget_s / 60:.1f} min each with {b.reserve * 100:.0f} % reserve): "
                f"{n} parts, one per battery")  # fmt: skip
        rows = [
            f"  part {p.index}: {len(p.drawing.strokes)} strokes, {p.flight_s / 60:.1f} min "
            f"({b.share(p.flight_s) * 100:.0f} % of a battery)"
            + (f", resumes the stroke at ({p.join_xy[0] * 1e3:+.1f}, {p.join_xy[1] * 1e3:+.1f}) mm"
               if p.join_xy else "")
            for p in self.parts
        ]  # fmt: skip
        return [head, *rows]


def overhead_s(cfg: Config, first_xy: np.ndarray, last_xy: np.ndarray) -> float:
    """Motor time (s) of a part's flight outside its trajectory: take-off at the parking spot,
    the moves to ``first_xy`` and back from ``last_xy`` (board frame, m), descent, hold, lift,
    the landing and the settles between (an upper estimate)."""
    f = cfg.flight
    park = np.asarray(cfg.battery.parking_xy_m, float)
    up = f.takeoff_height_m + f.approach_height_m
    d = float(np.linalg.norm(np.asarray(first_xy) - park) + np.linalg.norm(np.asarray(last_xy) - park))
    return (
        f.takeoff_height_m / f.takeoff_speed_mps + (d + 2 * up) / f.goto_speed_mps
        + f.approach_height_m / f.descend_speed_mps + f.hold_s + f.lift_height_m / f.lift_speed_mps
        + up / f.land_speed_mps + 8 * f.settle_s + SLACK_S
    )  # fmt: skip


def min_draw_s(drawing: Drawing, cfg: Config) -> float:
    """A lower bound on the time (s) to draw ``drawing``: its strokes at ``planning.speed_mps``,
    the pen-up travel at ``transit_speed_mps`` and a dwell per stroke (no acceleration)."""
    p = cfg.planning
    if not drawing.strokes:
        return 0.0
    pts = np.concatenate([np.asarray(s, float)[:, :2] for s in drawing.strokes])
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    ends = np.cumsum([len(s) for s in drawing.strokes])[:-1] - 1  # step k joins stroke ends
    up = float(step[ends].sum())
    down = float(step.sum()) - up
    return down / p.speed_mps + up / p.transit_speed_mps + len(drawing.strokes) * p.dwell_s


def refuse_early(drawing: Drawing, cfg: Config, battery: BatteryModel) -> None:
    """UserError (one line) if ``drawing`` cannot fit ``battery.max_parts`` batteries even at
    full speed: checked from its length before anything is planned."""
    est = min_draw_s(drawing, cfg)
    per = battery.budget_s - overhead_s(cfg, np.zeros(2), np.zeros(2))
    _refuse(math.ceil(est / per) if per > 0 else math.inf, est, battery, cfg, "at least ")


def _refuse(n: float, draw_s: float, battery: BatteryModel, cfg: Config, qual: str = "") -> None:
    if not math.isfinite(n):
        _too_small(battery, cfg)
    if n > cfg.battery.max_parts:
        raise UserError(
            f"the drawing takes {qual}{draw_s / 60:.1f} min to draw: {qual}{n} batteries of "
            f"{battery.budget_s / 60:.1f} min, more than battery.max_parts = {cfg.battery.max_parts}; "
            "draw it smaller or simpler, or raise battery.max_parts in a --config file"
        )


def _too_small(battery: BatteryModel, cfg: Config) -> None:
    raise UserError(
        f"one battery ({battery.budget_s:.0f} s with the reserve) does not cover a part's take-off, "
        f"moves and landing ({overhead_s(cfg, np.zeros(2), np.zeros(2)):.0f} s) with time to draw: "
        "check the [sim] battery_* settings and battery.reserve"
    )


def _cum(stroke: np.ndarray) -> np.ndarray:
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(stroke, axis=0), axis=1))]


def cut_stroke(stroke: np.ndarray, s0: float, s1: float) -> np.ndarray:
    """The piece of polyline ``stroke`` (N, 2) from arc length ``s0`` to ``s1`` (m), its ends
    interpolated (so two adjacent pieces share their cut point exactly)."""
    c = _cum(stroke)
    s1 = min(s1, c[-1])
    inner = (c > s0) & (c < s1)
    a = np.array([np.interp(s0, c, stroke[:, k]) for k in range(2)])
    b = np.array([np.interp(s1, c, stroke[:, k]) for k in range(2)])
    return np.vstack([a, stroke[inner], b])


def _piece(strokes: list[np.ndarray], a: tuple[int, float], b: tuple[int, float]) -> list[np.ndarray]:
    """The strokes between positions ``a`` and ``b`` (``b`` exclusive when its arc is 0)."""
    out = []
    for i in range(a[0], min(b[0], len(strokes) - 1) + 1):
        s0 = a[1] if i == a[0] else 0.0
        end = _cum(strokes[i])[-1]
        s1 = b[1] if i == b[0] else end
        if s1 - s0 > 1e-9:
            out.append(cut_stroke(strokes[i], s0, s1))
    return out


def _stroke_times(spans: list[tuple[str, float, float, int]], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each stroke's first (touch-down/dwell) and last (end of drawing) time in the plan (s)."""
    t0, t1 = np.full(n, np.nan), np.full(n, np.nan)
    for kind, a, b, i in spans:
        if 0 <= i < n:
            t0[i] = a if np.isnan(t0[i]) else min(t0[i], a)
            if kind == "stroke":
                t1[i] = b if np.isnan(t1[i]) else max(t1[i], b)
    for i in range(n):  # a stroke too short to plan: no time of its own
        prev = t1[i - 1] if i else 0.0
        t0[i] = prev if np.isnan(t0[i]) else t0[i]
        t1[i] = t0[i] if np.isnan(t1[i]) else t1[i]
    return t0, t1


def _arc_at(ref_xy: np.ndarray, t: np.ndarray, stroke: np.ndarray, t_start: float, t_cut: float,
            s_from: float) -> float:  # fmt: skip
    """Arc length (m) along ``stroke`` where the reference is at ``t_cut``: the reference's path
    length from ``t_start`` (where it is at ``s_from``), snapped to the nearest stroke point."""
    k0, k1 = np.searchsorted(t, [t_start, t_cut])
    seg = ref_xy[k0 : max(k1, k0 + 1)]
    s_est = s_from + float(np.linalg.norm(np.diff(seg, axis=0), axis=1).sum())
    c = _cum(stroke)
    dense = np.linspace(max(s_from, s_est - 0.02), min(c[-1], s_est + 0.02), 400)
    pts = np.column_stack([np.interp(dense, c, stroke[:, k]) for k in range(2)])
    return float(dense[np.argmin(np.linalg.norm(pts - ref_xy[min(k1, len(t) - 1)], axis=1))])


def split_plan(drawing: Drawing, cfg: Config, battery: BatteryModel | None = None) -> PartPlan:
    """``drawing`` in parts of at most ``battery.budget_s`` motor time each (one part if it fits).
    UserError if it needs more than ``battery.max_parts``."""
    from magnasketch.planning.checks import check_drawing
    from magnasketch.planning.planner import plan

    battery = battery or BatteryModel.from_config(cfg)
    strokes = [np.asarray(s, float)[:, :2] for s in check_drawing(drawing, cfg)]
    whole = plan(drawing, cfg)
    t, ref_xy = whole.reference.t, whole.reference.pos[:, :2]
    total = float(t[-1]) + overhead_s(cfg, strokes[0][0], strokes[-1][-1])
    if total <= battery.budget_s:
        p = Part(1, drawing, (0, 0.0), (len(strokes), 0.0), float(t[-1]), total)
        return PartPlan([p], battery, total)
    per = battery.budget_s - overhead_s(cfg, np.zeros(2), np.zeros(2))
    _refuse(math.ceil(float(t[-1]) / per) if per > 0 else math.inf, float(t[-1]), battery, cfg)
    t0, t1 = _stroke_times(whole.spans, len(strokes))
    parts: list[Part] = []
    pos, t_pos = (0, 0.0), 0.0  # where the next part starts, and when the whole plan is there
    while pos[0] < len(strokes):
        if len(parts) >= cfg.battery.max_parts:
            _refuse(len(parts) + 1, float(t[-1]), battery, cfg)
        shrink = 0.0
        for _ in range(6):
            end, t_end = _next_cut(strokes, t0, t1, t, ref_xy, pos, t_pos, per - shrink)
            pieces = _piece(strokes, pos, end)
            sub = Drawing(tuple(pieces), drawing.board_size_m)
            sub_s = float(plan(sub, cfg, check_board=False).reference.t[-1])
            flight = sub_s + overhead_s(cfg, pieces[0][0], pieces[-1][-1])
            if flight <= battery.budget_s or end == pos:
                break
            shrink += flight - battery.budget_s + 1.0
        if flight > battery.budget_s or (end[0] == pos[0] and end[1] <= pos[1] + 1e-9):
            _too_small(battery, cfg)
        parts.append(Part(len(parts) + 1, sub, pos, end, sub_s, flight, joins_previous=pos[1] > 0))
        pos, t_pos = end, t_end
    return PartPlan(parts, battery, float(t[-1]) + sum(p.flight_s - p.plan_s for p in parts))


def _next_cut(strokes: list[np.ndarray], t0: np.ndarray, t1: np.ndarray, t: np.ndarray,
              ref_xy: np.ndarray, pos: tuple[int, float], t_pos: float, limit_s: float,
              ) -> tuple[tuple[int, float], float]:  # fmt: skip
    """Where a part starting at ``pos`` (reached at ``t_pos`` in the whole plan) must end to take
    at most ``limit_s`` of drawing: after the last stroke that ends in time, else inside the
    stroke it starts in. Returns (position, its time in the whole plan)."""
    n = len(strokes)
    start_t = t0[pos[0]] if pos[1] == 0 else t_pos
    t_lim = start_t + max(limit_s, 1.0)
    if t1[-1] <= t_lim:
        return (n, 0.0), float(t1[-1])
    done = [i for i in range(pos[0], n) if t1[i] <= t_lim and (i > pos[0] or pos[1] == 0 or t1[i] > t_pos)]
    if done:
        i = done[-1]
        return (i + 1, 0.0), float(t1[i])
    i = pos[0]  # the stroke in progress does not fit: cut inside it
    s = _arc_at(ref_xy, t, strokes[i], start_t if pos[1] == 0 else t_pos, t_lim, pos[1])
    length = float(_cum(strokes[i])[-1])
    if length - s < SNAP_M:
        return (i + 1, 0.0), float(t1[i])
    return (i, s), t_lim
