"""Spatial error on the paper's flight logs and a 60 s synthetic log, side by side: the exact
KD-tree-pruned segment distance `analyze` uses, exact brute force over every segment, and a KD-tree
over the commanded path resampled every 0.1 mm (approximate).

Run: .venv/bin/python benchmarks/analyze_spatial.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from magnasketch.results import tracking as trk
from magnasketch.results.tracking import TrackedPath, load_tracked, spatial_errors_m

LOGS = Path(__file__).resolve().parents[2] / "shared" / "data" / "paper" / "flight_logs"


def kdtree_distance(tp, step_m: float = 1e-4) -> np.ndarray:
    """Nearest resampled point of the commanded xy path (upper bound, error <= step/2)."""
    pts = []
    for r in tp.runs():
        ref = tp.ref[r, :2]
        seg = np.diff(ref, axis=0)
        n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / step_m)).astype(int)
        for a, d, k in zip(ref[:-1], seg, n, strict=True):
            pts.append(a + np.linspace(0, 1, k, endpoint=False)[:, None] * d)
        pts.append(ref[-1:])
    return cKDTree(np.vstack(pts)).query(tp.est[:, :2])[0]


def best_of(f, reps: int = 3) -> float:
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def brute(tp) -> np.ndarray:
    runs = [tp.ref[r, :2] for r in tp.runs()]
    a = np.vstack([r[:-1] for r in runs])
    b = np.vstack([r[1:] for r in runs])
    return trk.distance_to_segments_brute(tp.est[:, :2], a, b)


def long_log(seconds: float = 60.0) -> TrackedPath:
    """A 60 s, 100 Hz spiral drawn with a 0.2 s lag and 1 mm noise."""
    rng = np.random.default_rng(0)
    t = np.arange(0, seconds, 0.01)
    r = 0.03 + 0.1 * t / seconds
    ref = np.column_stack([r * np.cos(t), r * np.sin(t), np.zeros_like(t)])
    est = np.roll(ref, 20, axis=0) + rng.normal(scale=0.001, size=ref.shape)
    start = np.zeros(len(t), bool)
    start[0] = True
    return TrackedPath("spiral_60s (synthetic)", "magnasketch", est, ref, start)


def main() -> None:
    cases = [(f.name, load_tracked(f)) for f in sorted(LOGS.glob("*/*.csv"))]
    cases.append(("spiral_60s (synthetic)", long_log()))
    print(
        f"{'log':<24} {'rows':>5} {'pruned ms':>9} {'brute ms':>9} {'brute/pruned':>12} "
        f"{'kdtree ms':>9} {'pruned=brute':>12} {'kdtree-exact um':>15}"
    )
    tot = np.zeros(3)
    for name, tp in cases:
        ex = spatial_errors_m(tp)
        tt = np.array(
            [best_of(lambda tp=tp: spatial_errors_m(tp)), best_of(lambda tp=tp: brute(tp), 1),
             best_of(lambda tp=tp: kdtree_distance(tp))]
        )  # fmt: skip
        tot += tt
        same = np.array_equal(ex, brute(tp)) or np.abs(ex - brute(tp)).max() < 1e-15
        diff = np.abs(kdtree_distance(tp) - ex).max()
        print(
            f"{name:<24} {len(tp):>5} {1e3 * tt[0]:9.2f} {1e3 * tt[1]:9.2f} {tt[1] / tt[0]:12.1f} "
            f"{1e3 * tt[2]:9.2f} {str(same):>12} {1e6 * diff:15.1f}"
        )
    print(f"{'total':<24} {'':>5} {1e3 * tot[0]:9.2f} {1e3 * tot[1]:9.2f} {tot[1] / tot[0]:12.1f} "
          f"{1e3 * tot[2]:9.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
