"""A ~15-minute drawing flown in the simulator in parts, one battery each (docs/battery.md).

The drawing: an Archimedean spiral (one stroke longer than a battery, so a cut falls inside it)
between two fields of vertical lines, drawn slowly (``planning.speed_mps`` 0.018 m/s) so that it
takes about 15 minutes without covering the board. Default ``cf21`` drone and battery (5.0 min to
3.4 V, 4.0 min per part with the 20 % reserve), Lighthouse noise on, the board re-checked before
the flight (``sim.board_recheck``). Prints the parts, the whole drawing's ink metrics and the ink at
each join, the wall time and the peak memory.

    python benchmarks/battery_parts.py [--out out/bench-battery] [--speed 0.018]
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np


def drawing_svg(path: Path) -> None:
    """The test drawing as an SVG in mm, 360 x 260 (the default drawable area)."""
    th = np.linspace(2 * np.pi, 2 * np.pi * 28, 6000)
    r = 4.0 / (2 * np.pi) * th  # pitch 4 mm, out to 112 mm
    sx, sy = 180 + r * np.cos(th), 130 + r * np.sin(th)
    spiral = " ".join(f"{x:.2f},{y:.2f}" for x, y in zip(sx, sy, strict=True))
    lines = []
    for x in [*np.arange(5.0, 60.0, 5.0), *np.arange(305.0, 360.0, 5.0)]:
        lines.append(f'<polyline points="{x:.1f},10 {x:.1f},250" />')
    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" width="360mm" height="260mm" viewBox="0 0 360 260">'
        '<g fill="none" stroke="black">' + "".join(lines[: len(lines) // 2])
        + f'<polyline points="{spiral}" />' + "".join(lines[len(lines) // 2 :]) + "</g></svg>"
    )  # fmt: skip
    path.write_text(svg)


def rescore(folder: Path, cfg) -> dict:  # noqa: ANN001
    """The whole drawing's metrics from the flown folder's files (the joined log, the strokes,
    each part's metrics.json), as :func:`magnasketch.results.parts_metrics.whole_metrics` has them."""
    from types import SimpleNamespace

    from magnasketch.drawing import read_strokes_svg
    from magnasketch.flight.parts import read_manifest
    from magnasketch.planning.battery import BatteryModel
    from magnasketch.results.parts_metrics import whole_metrics

    flights, _ = read_manifest(folder)
    old = json.loads((folder / "metrics.json").read_text())["parts"]
    results = [SimpleNamespace(status=p["status"], reason=p["reason"]) for p in old]
    strokes = read_strokes_svg(folder / "strokes.svg").strokes
    return whole_metrics(folder / "log.csv", strokes, flights, results,
                         BatteryModel.from_config(cfg).share)  # fmt: skip


def main() -> None:
    from magnasketch.config import load_config
    from magnasketch.pipeline import run_draw

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/bench-battery"))
    ap.add_argument("--speed", type=float, default=0.018, help="planning.speed_mps (m/s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--score-only", action="store_true",
                    help="only score the flown --out again (the ink metrics as the code now has them)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    svg = a.out / "long.svg"
    drawing_svg(svg)
    cfg = load_config("cf21", overrides={"planning": {"speed_mps": a.speed},
                                         "sim": {"board_recheck": True}})  # fmt: skip
    t0 = time.perf_counter()
    if a.score_only:
        m, wall = rescore(a.out / "draw", cfg), json.loads((a.out / "summary.json").read_text())["wall_s"]
    else:
        run_draw(str(svg), a.out / "draw", cfg, seed=a.seed)
        wall = time.perf_counter() - t0
        m = rescore(a.out / "draw", cfg)
    parts = m.get("parts", [])
    print(f"\n{len(parts)} parts; wall time {wall / 60:.1f} min; peak memory "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")  # fmt: skip
    for p in parts:
        print(f"  part {p['index']}: {p['status']}, flight {p['flight_s']:.0f} s "
              f"(planned {p['planned_flight_s']:.0f} s, {p['battery_share'] * 100:.0f} % of a "
              f"battery), coverage {p['coverage'] * 100:.1f} %")  # fmt: skip
    total = sum(p["flight_s"] or 0 for p in parts)
    print(f"flight time, all parts: {total:.0f} s = {total / 60:.1f} min")
    print(f"whole drawing: coverage {m['coverage'] * 100:.2f} %, spatial mean "
          f"{m['spatial_error_mean_m'] * 1e3:.2f} mm (p95 {m['spatial_error_p95_m'] * 1e3:.2f}), "
          f"stray ink {m['stray_ink_m'] * 1e3:.1f} mm of {m['ink_length_m']:.2f} m")  # fmt: skip
    print(f"  shape (after the best rigid fit): mean {m['aligned_spatial_error_mean_m'] * 1e3:.2f} mm, "
          f"coverage {m['aligned_coverage'] * 100:.2f} %")  # fmt: skip
    for k, j in enumerate(m.get("joins", []), 2):
        print(f"  join before part {k} at ({j['xy_m'][0] * 1e3:+.1f}, {j['xy_m'][1] * 1e3:+.1f}) mm: "
              f"coverage {j['coverage'] * 100:.1f} %, stray ink {j['stray_ink_m'] * 1e3:.2f} mm, "
              f"longest gap {j['gap_m'] * 1e3:.1f} mm")  # fmt: skip
    if not a.score_only:
        (a.out / "summary.json").write_text(json.dumps({"wall_s": wall, "metrics": m}, indent=1,
                                                       default=str))  # fmt: skip


if __name__ == "__main__":
    main()
