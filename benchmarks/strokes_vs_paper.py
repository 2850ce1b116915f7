"""Side by side on the paper's text images: the paper's route vs ours, in image pixels.

Paper: Zhang-Suen skeleton pixels ordered by nearest neighbour from the first pixel (what its
TSP step amounts to); a step over 1.5 px is a pen-up move. Ours: the same skeleton as a graph,
spurs pruned, junctions merged, Euler trails, then greedy + 2-opt ordering with reversal from
the same start pixel. Pen-up travel excludes the move to the first stroke for both.

Checks printed per image: pen-up travel ratio (target <= 0.60), lifts, drawn length vs the
paper route's pen-down length (target within 5%), skeleton coverage and double-drawn share.

Run: .venv/bin/python benchmarks/strokes_vs_paper.py [PAPER_IMAGES_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from skimage.morphology import skeletonize

from magnasketch.drawing.geometry import resample, total_length
from magnasketch.drawing.ordering import merge_strokes, order_strokes, pen_up_length
from magnasketch.drawing.raster import ink_mask, load_grey, mask_strokes

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "paper" / "images"


def paper_route(skel: np.ndarray) -> tuple[np.ndarray, float, float, int]:
    """Nearest-neighbour pixel order from the first pixel: (start, pen-down, pen-up, lifts)."""
    ys, xs = np.nonzero(skel)
    P = np.column_stack([xs, ys]).astype(float)
    tree = cKDTree(P)
    left = np.ones(len(P), bool)
    cur, down, up, lifts = 0, 0.0, 0.0, 0
    left[0] = False
    for _ in range(len(P) - 1):
        k = 8
        while True:
            d, i = tree.query(P[cur], k=min(k, len(P)))
            ok = left[i]
            if ok.any():
                j = int(np.argmax(ok))
                nxt, dist = int(i[j]), float(d[j])
                break
            if k >= len(P):
                raise RuntimeError("no pixel left")
            k *= 4
        if dist <= 1.5:
            down += dist
        else:
            up += dist
            lifts += 1
        left[nxt] = False
        cur = nxt
    return P[0], down, up, lifts


def ours(ink: np.ndarray, start: np.ndarray, smooth_px: float) -> list[np.ndarray]:
    strokes = mask_strokes(ink, smooth_px=smooth_px)
    strokes = merge_strokes(strokes, 0.5)
    return order_strokes(strokes, start)


def double_drawn_share(strokes: list[np.ndarray]) -> float:
    """Share of drawn sample points (0.5 px apart) lying on another part of the drawing."""
    samples = [resample(s, 0.5) for s in strokes]
    dense = np.concatenate(samples)
    own = np.concatenate([np.full(len(s), i) for i, s in enumerate(samples)])
    pairs = cKDTree(dense).query_pairs(0.3, output_type="ndarray")
    other = (own[pairs[:, 0]] != own[pairs[:, 1]]) | (np.abs(pairs[:, 0] - pairs[:, 1]) > 8)
    return len(np.unique(pairs[other].ravel())) / len(dense)


def main() -> None:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    if not (folder / "hello.png").exists():
        sys.exit(f"the paper's images are not in {folder}: pass their folder as the argument")
    print(
        f"{'image':16} {'route':8} {'strokes':>7} {'lifts':>5} {'pen-up px':>9} "
        f"{'drawn px':>9} {'vs paper':>8} {'cover':>6} {'twice':>6}"
    )
    for name in ("hello.png", "ashley.png", "acsi_words.png"):
        ink = ink_mask(load_grey(folder / name), -1.0, False, name)
        skel = skeletonize(ink)
        start, down, up, lifts = paper_route(skel)
        print(
            f"{name:16} {'paper':8} {lifts + 1:7d} {lifts:5d} {up:9.1f} {down:9.1f} "
            f"{'1.000':>8} {'1.000':>6} {'-':>6}"
        )
        ys, xs = np.nonzero(skel)
        pix = np.column_stack([xs, ys])
        for label, smooth in (("ours", 0.7), ("ours-raw", 0.0)):
            s = ours(ink, start, smooth)
            pu = pen_up_length(s)
            drawn = total_length(s)
            dense = np.concatenate([resample(k, 0.5) for k in s])
            cover = float((cKDTree(dense).query(pix)[0] <= 1.5).mean())
            print(
                f"{'':16} {label:8} {len(s):7d} {len(s) - 1:5d} {pu:9.1f} {drawn:9.1f} "
                f"{drawn / down:8.3f} {cover:6.3f} {double_drawn_share(s):6.3f}"
            )
            if label == "ours":
                print(
                    f"{'':16} -> pen-up travel {pu / up:.2f}x the paper's "
                    f"({100 * (1 - pu / up):.0f}% less), lifts {len(s) - 1} vs {lifts}"
                )


if __name__ == "__main__":
    main()
