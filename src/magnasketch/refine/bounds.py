"""Where refine's setpoints may go: inside the flight volume and over the board, always.

Per setpoint (board frame, m, unless named world):
- over the board: |x| <= ``board.width_m`` / 2, |y| <= ``board.height_m`` / 2 (or, for a sample
  draw itself put beyond the edge, no further out than draw put it);
- inside ``flight.volume_min_m`` .. ``volume_max_m`` (world frame, through the board pose);
- not lower than the deeper of the planner's preload (``-planning.preload_m``) and where
  ``draw`` put that setpoint (draw's own learning already presses some below the preload) where
  the stylus is meant to draw, and not lower than draw's setpoint where it is meant to be off
  the board (``inking`` False): refine never pushes the stylus harder into the board than draw
  did, nor onto it between strokes;
- at most ``max_change_m`` per axis from where ``draw`` put it, and within
  ``flight.max_command_offset_m`` of the trajectory (what the pre-flight check allows).

:meth:`SetpointBounds.clip` scales each offending sample's update back towards the previous
setpoints (which are inside) until it is inside; :meth:`SetpointBounds.check` refuses setpoints
that are not, before a flight.
"""

from __future__ import annotations

import numpy as np

from magnasketch.board import BoardPose
from magnasketch.config import Config
from magnasketch.errors import UserError
from magnasketch.trajectory import Trajectory

_EPS = 1e-9


class SetpointBounds:
    """The bounds for setpoints of ``traj`` (whose ``command`` are draw's setpoints);
    ``inking`` (N,): where the stylus is meant to draw (default: where the trajectory is at or
    below the board surface)."""

    def __init__(self, traj: Trajectory, cfg: Config, board: BoardPose, max_change_m: float = 0.02,
                 inking: np.ndarray | None = None) -> None:  # fmt: skip
        assert traj.command is not None
        down = traj.pos[:, 2] <= 0.0 if inking is None else np.asarray(inking, bool)
        self.traj, self.board = traj, board
        self.start = np.array(traj.command, float)
        # draw's own setpoints are what refine starts from: one its learning put a fraction of a
        # millimetre past the edge widens the board there, for that sample only
        half = np.array([cfg.board.width_m / 2, cfg.board.height_m / 2])
        self.half = np.maximum(half, np.abs(self.start[:, 0:2]))
        self.vmin = np.asarray(cfg.flight.volume_min_m, float)
        self.vmax = np.asarray(cfg.flight.volume_max_m, float)
        self.z_floor = np.where(
            down, np.minimum(self.start[:, 2], -cfg.planning.preload_m), self.start[:, 2]
        )
        self.max_change = float(max_change_m)
        self.max_offset = float(cfg.flight.max_command_offset_m)

    def violations(self, cmd: np.ndarray) -> dict[str, np.ndarray]:
        """Per rule, the samples (N,) of ``cmd`` (N, 3) that break it."""
        cmd = np.asarray(cmd, float)
        w = self.board.pos_to_world(cmd)
        return {
            "off the board": np.any(np.abs(cmd[:, 0:2]) > self.half + _EPS, axis=1),
            "outside the flight volume": np.any((w < self.vmin - _EPS) | (w > self.vmax + _EPS), axis=1),
            "below the preload depth": cmd[:, 2] < self.z_floor - _EPS,
            "too far from draw's setpoints": np.any(
                np.abs(cmd - self.start) > self.max_change + _EPS, axis=1
            ),
            "too far from the trajectory": np.linalg.norm(cmd - self.traj.pos, axis=1)
            > self.max_offset + _EPS,
        }  # fmt: skip

    def inside(self, cmd: np.ndarray) -> np.ndarray:
        """(N,) True where a setpoint keeps every rule."""
        bad = np.zeros(len(cmd), bool)
        for m in self.violations(cmd).values():
            bad |= m
        return ~bad

    def describe(self, cmd: np.ndarray) -> str:
        """Which rules ``cmd`` breaks, with how many samples each ('' if none)."""
        return ", ".join(
            f"{int(m.sum())} {why}" for why, m in self.violations(cmd).items() if m.any()
        )

    def check(self, cmd: np.ndarray) -> None:
        """UserError naming the first setpoint outside, if any."""
        for why, mask in self.violations(cmd).items():
            if mask.any():
                k = int(np.argmax(mask))
                x, y, z = cmd[k]
                raise UserError(
                    f"setpoint {k} at ({x:+.4f}, {y:+.4f}, {z:+.4f}) m (board frame) is {why}: "
                    "refusing to fly it"
                )

    def clip(
        self, prev: np.ndarray, new: np.ndarray, iterations: int = 30
    ) -> tuple[np.ndarray, int]:
        """``new`` with each offending sample moved back along its update towards ``prev`` (which
        must be inside) until it is inside (bisection), the height first (x, y held at ``prev``),
        then x and y (at that height), so that a height held at its floor does not hold back x
        and y too; and how many samples were moved."""
        prev, new = np.asarray(prev, float), np.asarray(new, float)
        if not self.inside(prev).all():
            self.check(prev)
        z_new = prev.copy()
        z_new[:, 2] = new[:, 2]
        mid = self._back_off(prev, z_new, iterations)
        xy_new = new.copy()
        xy_new[:, 2] = mid[:, 2]
        out = self._back_off(mid, xy_new, iterations)
        return out, int(np.count_nonzero(np.any(np.abs(out - new) > 1e-12, axis=1)))

    def _back_off(self, prev: np.ndarray, new: np.ndarray, iterations: int) -> np.ndarray:
        bad = ~self.inside(new)
        if not bad.any():
            return new.copy()
        idx = np.flatnonzero(bad)
        lo, hi = np.zeros(len(idx)), np.ones(len(idx))
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            trial = new.copy()
            trial[idx] = prev[idx] + mid[:, None] * (new[idx] - prev[idx])
            ok = self.inside(trial)[idx]
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        out = new.copy()
        out[idx] = prev[idx] + lo[:, None] * (new[idx] - prev[idx])
        return out
