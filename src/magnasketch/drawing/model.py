"""The Drawing: ordered strokes on the board.

Board frame: origin at the board centre, x right, y up, metres. Each stroke is an (N, 2) array
drawn from its first to its last point with the pen down; between strokes the pen is lifted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Drawing:
    """Ordered strokes (each (N, 2) float64, metres, board frame) and the board they fit on."""

    strokes: tuple[np.ndarray, ...]
    board_size_m: tuple[float, float] = (0.40, 0.30)

    @property
    def pen_down_m(self) -> float:
        """Total stroke length (m)."""
        return float(sum(np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in self.strokes))

    @property
    def pen_up_m(self) -> float:
        """Travel between consecutive strokes, end to next start (m)."""
        return float(
            sum(
                np.linalg.norm(b[0] - a[-1])
                for a, b in zip(self.strokes, self.strokes[1:], strict=False)
            )
        )

    @property
    def lifts(self) -> int:
        """Pen lifts between strokes."""
        return max(len(self.strokes) - 1, 0)

    def bbox_m(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of all strokes (m, board frame); zeros when empty."""
        if not self.strokes:
            return (0.0, 0.0, 0.0, 0.0)
        allp = np.concatenate(self.strokes)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def summary(self) -> dict[str, object]:
        """Numbers scripts read: strokes, pen_down_m, pen_up_m, lifts, bbox_m, board_size_m."""
        return {
            "strokes": len(self.strokes),
            "pen_down_m": round(self.pen_down_m, 6),
            "pen_up_m": round(self.pen_up_m, 6),
            "lifts": self.lifts,
            "bbox_m": [round(v, 6) for v in self.bbox_m()],
            "board_size_m": list(self.board_size_m),
        }
