"""Stroke pipeline speed, measured side by side in one run.

1. A 10,000-line SVG (100 wavy chains cut into 100 <line> elements each, shuffled, half of them
   reversed): our load_drawing (parse + fit + merge + order) vs vpype's own CLI
   (`vpype read linemerge linesort --two-opt write`) as a subprocess, and vpype's same pipeline
   in-process. Pen-up travel of each result is printed too (board metres).
2. A 10,000-path SVG (a 100 x 100 grid of small random cubics, arcs and lines, a stand-in for
   vpype's skull): our load_drawing, wall and CPU time, and peak memory (tracemalloc's peak of
   Python allocations during the call, and the process's peak resident set).
3. A text image (the paper's hello.png, or a rendered one): load_drawing after warm-up.

Run: .venv/bin/python benchmarks/strokes_speed.py
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from magnasketch.config import load_config
from magnasketch.drawing import load_drawing, read_strokes_svg

HELLO = Path(__file__).resolve().parents[2] / "shared" / "data" / "paper" / "images" / "hello.png"


def make_svg(path: Path, chains: int = 100, per_chain: int = 100, seed: int = 0) -> int:
    rng = np.random.default_rng(seed)
    segs = []
    for c in range(chains):
        x = np.linspace(20, 980, per_chain + 1)
        y = 20 + c * 9.5 + 3 * np.sin(x / 40 + c)
        pts = np.column_stack([x, y])
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            segs.append((a, b) if rng.random() < 0.5 else (b, a))
    order = rng.permutation(len(segs))
    body = "\n".join(
        f'<line x1="{segs[i][0][0]:.3f}" y1="{segs[i][0][1]:.3f}" '
        f'x2="{segs[i][1][0]:.3f}" y2="{segs[i][1][1]:.3f}"/>'
        for i in order
    )
    path.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="1000px" height="1000px" '
        f'viewBox="0 0 1000 1000"><g stroke="black">{body}</g></svg>'
    )
    return len(segs)


def make_paths_svg(path: Path, n: int = 10_000, seed: int = 1) -> int:
    """``n`` <path>s on a 100 x 100 grid of 10 px cells (1000 px page), each a random cubic
    curve, arc or two-segment line inside its cell, some cells a shape drawn twice; the rows
    in 10 groups with small rotations (a drawing, not a blot: lines about a mm apart on the
    board, like vpype's skull)."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    rows: list[list[str]] = [[] for _ in range(10)]
    for i in range(n):
        x, y = 10.0 * (i % side) + 2, 10.0 * (i // side) + 2
        a, b, c, d, e, f = rng.uniform(0, 6, 6)
        if i % 3 == 0:
            dd = f"M{x + a:.2f} {y + b:.2f} C{x + c:.2f} {y:.2f} {x + d:.2f} {y + 6:.2f} {x + e:.2f} {y + f:.2f}"
        elif i % 3 == 1:
            dd = f"M{x:.2f} {y + 3:.2f} a3 3 0 {int(a > 3)} 1 6 0"
        else:
            dd = f"M{x:.2f} {y:.2f} l{a:.2f} {b:.2f} l{c - 3:.2f} {d - 3:.2f}"
        rows[(i // side) % 10].append(f'<path d="{dd}"/>')
    groups = "\n".join(
        f'<g transform="rotate({0.2 * k:.1f} 500 500)">' + "".join(r) + "</g>"
        for k, r in enumerate(rows)
    )
    path.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="1000" height="1000">'
        f'<g fill="none" stroke="black" stroke-width="1">{groups}</g></svg>'
    )
    return n


def timed(fn) -> tuple[float, float]:
    """(wall s, CPU s) of one call."""
    t, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t, time.process_time() - c


def timed_with_memory(fn) -> tuple[float, float, float]:
    """(wall s, CPU s, tracemalloc peak MB) of one call."""
    import tracemalloc

    tracemalloc.start()
    t, c = time.perf_counter(), time.process_time()
    fn()
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return wall, cpu, peak


def best_of(fn, n: int = 3) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def vpype_pen_up_m(svg_out: Path) -> tuple[int, float]:
    import vpype as vp

    lc, w, h = vp.read_svg(str(svg_out), quantization=1.0, crop=False)
    lines = [np.column_stack([ln.real, ln.imag]) for ln in lc]
    up = sum(np.linalg.norm(b[0] - a[-1]) for a, b in zip(lines, lines[1:], strict=False))
    ext = np.ptp(np.concatenate(lines), axis=0)
    scale = min(0.36 / ext[0], 0.26 / ext[1])  # fit to our default drawable area, as ours does
    return len(lines), float(up) * scale


def main() -> None:
    cfg = load_config()
    tmp = Path(tempfile.mkdtemp())
    svg = tmp / "lines.svg"
    n = make_svg(svg)
    load_drawing(str(svg), cfg)  # warm-up: imports, numba cache
    t_ours, d = best_of(lambda: load_drawing(str(svg), cfg))
    print(
        f"{n} <line> SVG  ours (parse+fit+merge+2-opt): {t_ours:.3f} s -> "
        f"{len(d.strokes)} strokes, pen-up {d.pen_up_m:.3f} m"
    )

    import vpype as vp
    import vpype_cli

    def vp_inproc():
        lc, w, h = vp.read_svg(str(svg), quantization=0.1, crop=False)
        doc = vp.Document(lc)
        return vpype_cli.execute("linemerge linesort --two-opt", doc)

    t_vin, _ = best_of(vp_inproc)
    print(f"{'':14}vpype in-process (read linemerge linesort --two-opt): {t_vin:.3f} s")
    exe = Path(sys.executable).parent / "vpype"
    exe = exe if exe.exists() else Path(shutil.which("vpype") or "vpype")
    out = tmp / "vp_out.svg"
    cmd = [str(exe), "read", str(svg), "linemerge", "linesort", "--two-opt", "write", str(out)]
    t_vcli, _ = best_of(lambda: subprocess.run(cmd, check=True, capture_output=True), n=2)
    ns, up = vpype_pen_up_m(out)
    print(
        f"{'':14}vpype CLI subprocess: {t_vcli:.3f} s -> {ns} strokes, pen-up "
        f"{up:.3f} m (scaled to our board)"
    )
    print(
        f"{'':14}ratio: ours / vpype CLI = {t_ours / t_vcli:.2f}, "
        f"ours / vpype in-process = {t_ours / t_vin:.2f}"
    )

    import os
    import resource

    paths = tmp / "paths.svg"
    make_paths_svg(paths)
    load_drawing(str(paths), cfg)
    for name, f in (("10,000-path SVG (grid of curves, arcs, lines; 10 rotated groups)", paths),
                    ("10,000-line SVG", svg)):  # fmt: skip
        runs = [timed(lambda f=f: load_drawing(str(f), cfg)) for _ in range(3)]
        wall, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
        _, _, peak = timed_with_memory(lambda f=f: load_drawing(str(f), cfg))
        d = load_drawing(str(f), cfg)
        print(
            f"{name}: {wall:.3f} s wall, {cpu:.3f} s CPU (best of 3) -> {len(d.strokes)} "
            f"strokes; peak Python memory {peak:.0f} MB (tracemalloc, a separate run)"
        )
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"process peak RSS so far {rss:.0f} MB; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")  # fmt: skip

    if HELLO.exists():
        img = HELLO
    else:  # CI without the shared data: a rendered word stands in
        from PIL import Image, ImageDraw, ImageFont

        img = tmp / "word.png"
        im = Image.new("L", (460, 180), 255)
        ImageDraw.Draw(im).text((10, 10), "hello", font=ImageFont.load_default(size=120), fill=0)
        im.save(img)
    load_drawing(str(img), cfg)
    t_img, d = best_of(lambda: load_drawing(str(img), cfg), n=5)
    print(f"text image {img.name}: {t_img * 1000:.1f} ms after warm-up -> {len(d.strokes)} strokes")
    strokes_svg = tmp / "strokes.svg"
    from magnasketch.drawing import write_strokes_svg

    write_strokes_svg(d, strokes_svg)
    t_rd, _ = best_of(lambda: read_strokes_svg(strokes_svg), n=5)
    print(f"strokes.svg read back: {t_rd * 1000:.1f} ms")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
