"""The comparison's outputs: comparison.csv (one row per drawing, method and seed), comparison.md
(the paper's table and our spatial metrics), comparison.json (the summary) and comparison.png (the
ink of each method)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.fileio import atomic_path, atomic_write_text

NUMERIC = (
    "x_cm",
    "y_cm",
    "z_cm",
    "spatial_mean_mm",
    "spatial_p95_mm",
    "coverage_pct",
    "stray_ink_mm",
    "drawing_s",
)


def firmware(method: str) -> str:
    """The firmware a method's row assumes (the paper's methods: the one the paper flew)."""
    return "2026.08" if method == "ours" else "2024.x"


def summarize(rows: list[dict[str, Any]], methods: tuple[str, ...]) -> list[dict[str, Any]]:
    """Per method: mean and SD across drawings of the per-drawing means over seeds."""
    out = []
    for method in methods:
        mrows = [r for r in rows if r["method"] == method]
        per_drawing: dict[str, list[dict[str, Any]]] = {}
        for r in mrows:
            per_drawing.setdefault(r["drawing"], []).append(r)
        entry: dict[str, Any] = {"method": method, "drawings": len(per_drawing)}
        for key in NUMERIC:
            means = np.array([np.nanmean([r[key] for r in rs]) for rs in per_drawing.values()])
            entry[key] = float(np.mean(means)) if len(means) else math.nan
            entry[key + "_sd"] = float(np.std(means, ddof=1)) if len(means) > 1 else 0.0
        out.append(entry)
    return out


def write_outputs(out: Path, rows, inks, drawings, methods) -> None:  # type: ignore[no-untyped-def]
    """Write the four comparison files into ``out``; ``inks``: (drawing, method) -> ink.png."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0].keys()))
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.5g}" if isinstance(v, float) else v) for k, v in r.items()})
    atomic_write_text(out / "comparison.csv", buf.getvalue())
    summ = summarize(rows, methods)
    lines = [
        f"# Magnasketch comparison: {', '.join(drawings)} ({len(rows) // max(len(drawings) * len(methods), 1)} seeds)",
        "",
        "Mean absolute temporal error (estimate - commanded position at each setpoint), cm, mean +- SD",
        "across drawings, as in the paper's table:",
        "",
        "| Method | firmware | X +- SD (cm) | Y +- SD (cm) | Z +- SD (cm) |",
        "|---|---|---|---|---|",
    ]
    for s in summ:
        lines.append(
            f"| {s['method']} | {firmware(s['method'])} | "
            + " | ".join(f"{s[k]:.2f} +- {s[k + '_sd']:.2f}" for k in ("x_cm", "y_cm", "z_cm"))
            + " |"
        )
    lines += [
        "",
        "Spatial metrics (ink against the intended strokes):",
        "",
        "| Method | mean (mm) | p95 (mm) | coverage (%) | stray ink (mm) | inking time, flown (s) |",
        "|---|---|---|---|---|---|",
    ]
    for s in summ:
        lines.append(
            f"| {s['method']} | "
            + " | ".join(
                f"{s[k]:.2f}"
                for k in (
                    "spatial_mean_mm",
                    "spatial_p95_mm",
                    "coverage_pct",
                    "stray_ink_mm",
                    "drawing_s",
                )
            )
            + " |"
        )
    lines += ["", "The paper's methods fly on the firmware the paper flew (no PID reset when the setpoint",
              "mode changes); ours on the current firmware (2026.08). The inking time is measured in",
              "each flight's log, from the first to the last inked sample."]  # fmt: skip
    atomic_write_text(out / "comparison.md", "\n".join(lines) + "\n")
    atomic_write_text(out / "comparison.json", json.dumps(summ, indent=1))
    _ink_figure(out / "comparison.png", inks, drawings, methods)


def _ink_figure(path: Path, inks, drawings, methods) -> None:  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    fig, axes = plt.subplots(
        len(drawings),
        len(methods),
        figsize=(3.2 * len(methods), 2.6 * len(drawings)),
        squeeze=False,
    )
    for i, d in enumerate(drawings):
        for j, m in enumerate(methods):
            ax = axes[i][j]
            p = inks.get((d, m))
            if p is not None and Path(p).is_file():
                ax.imshow(Image.open(p))
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(m)
            if j == 0:
                ax.set_ylabel(d)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
