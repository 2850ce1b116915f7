"""The paper's error table for flight logs: per file and per group (mean +- SD across files).

Temporal error (the paper's metric): mean absolute estimate - commanded per axis. Spatial error:
xy distance from each estimate to the commanded path (mean and a percentile). Lag: the shift of the
estimate behind the command that best explains the temporal error, and the xy error left after it
(in rows for the paper's untimed logs, in s for ours). Values are kept in
metres; :func:`format_table` shows cm (temporal) and mm (spatial) like the paper. The SD across files
is the sample SD (ddof = 1), which is what reproduces the paper's table.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from magnasketch.errors import UserError
from magnasketch.results.settings import DEFAULT_RESULTS, ResultsConfig
from magnasketch.results.tracking import (
    TrackedPath,
    best_lag,
    load_tracked,
    spatial_errors_m,
    temporal_errors_m,
)


@dataclass(frozen=True)
class FileMetrics:
    """One flight. Errors in metres."""

    name: str
    fmt: str
    rows: int
    mean_abs_x_m: float
    mean_abs_y_m: float
    mean_abs_z_m: float
    spatial_mean_m: float
    spatial_p_m: float
    spatial_max_m: float
    lag_rows: int = 0
    lag_s: float | None = None
    lag_xy_mean_m: float = float("nan")


@dataclass(frozen=True)
class GroupMetrics:
    """Mean and sample SD across a group's files of their per-file numbers (metres)."""

    name: str
    files: tuple[str, ...]
    mean_xyz_m: tuple[float, float, float]
    sd_xyz_m: tuple[float, float, float]
    spatial_mean_m: float
    spatial_sd_m: float
    spatial_p_mean_m: float


@dataclass(frozen=True)
class Analysis:
    """Per-file and per-group results; ``percentile`` is the spatial percentile reported (%)."""

    files: tuple[FileMetrics, ...]
    groups: tuple[GroupMetrics, ...]
    percentile: float
    tracks: tuple[TrackedPath, ...] = ()
    """The scored rows of each file, in the order of ``files`` (for plots)."""


def file_metrics(tp: TrackedPath, cfg: ResultsConfig = DEFAULT_RESULTS) -> FileMetrics:
    """Errors of one flight."""
    e = np.abs(temporal_errors_m(tp)).mean(axis=0)
    d = spatial_errors_m(tp)
    lag, lag_err = best_lag(tp, cfg.max_lag_rows)
    dt = float(np.median(np.diff(tp.t))) if tp.t is not None and len(tp.t) > 1 else None
    return FileMetrics(
        name=tp.name,
        fmt=tp.fmt,
        rows=len(tp),
        mean_abs_x_m=float(e[0]),
        mean_abs_y_m=float(e[1]),
        mean_abs_z_m=float(e[2]),
        spatial_mean_m=float(d.mean()),
        spatial_p_m=float(np.percentile(d, cfg.spatial_percentile)),
        spatial_max_m=float(d.max()),
        lag_rows=lag,
        lag_s=lag * dt if dt is not None else None,
        lag_xy_mean_m=lag_err,
    )


def _sd(v: np.ndarray) -> np.ndarray:
    return v.std(axis=0, ddof=1) if len(v) > 1 else np.zeros(v.shape[1:])


def group_metrics(name: str, files: Sequence[FileMetrics]) -> GroupMetrics:
    """Mean +- sample SD across ``files`` (SD 0 for a single file)."""
    if not files:
        raise UserError(f"group {name} has no files")
    xyz = np.array([[f.mean_abs_x_m, f.mean_abs_y_m, f.mean_abs_z_m] for f in files])
    sp = np.array([[f.spatial_mean_m, f.spatial_p_m] for f in files])
    m, s = xyz.mean(axis=0), _sd(xyz)
    return GroupMetrics(
        name=name,
        files=tuple(f.name for f in files),
        mean_xyz_m=(float(m[0]), float(m[1]), float(m[2])),
        sd_xyz_m=(float(s[0]), float(s[1]), float(s[2])),
        spatial_mean_m=float(sp[:, 0].mean()),
        spatial_sd_m=float(_sd(sp[:, :1])[0]),
        spatial_p_mean_m=float(sp[:, 1].mean()),
    )


def parse_group(spec: str) -> tuple[str, list[Path]]:
    """``NAME=a.csv,b.csv`` -> (NAME, [paths]). Items with ``*?[`` are globbed here (the shell
    does not expand ``NAME=runs/*/log.csv``); a pattern matching nothing is an error."""
    import glob

    name, sep, rest = spec.partition("=")
    name = name.strip()
    files: list[Path] = []
    for item in (x.strip() for x in rest.split(",")):
        if not item:
            continue
        if any(c in item for c in "*?["):
            hits = sorted(glob.glob(item))
            if not hits:
                raise UserError(f"--group {name}: no file matches {item!r}")
            files += [Path(h) for h in hits]
        else:
            files.append(Path(item))
    if not sep or not name or not files:
        raise UserError(f"--group {spec!r}: write it as NAME=FILE1.csv,FILE2.csv")
    return name, files


def analyze(
    logs: Sequence[str | Path] = (),
    groups: Sequence[tuple[str, Sequence[str | Path]]] = (),
    cfg: ResultsConfig = DEFAULT_RESULTS,
) -> Analysis:
    """Score every log; groups get mean +- SD. Without groups, several logs form a group ``all``.

    A file named both on its own and in a group is read once.
    """
    order: list[Path] = [Path(p) for p in logs]
    for _, fs in groups:
        order += [Path(p) for p in fs]
    if not order:
        raise UserError("no flight logs given: pass LOG.csv files or --group NAME=FILES")
    cache: dict[Path, FileMetrics] = {}
    given: dict[Path, Path] = {}
    tracks: dict[Path, TrackedPath] = {}
    for p in order:
        key = p.resolve()
        if key not in cache:
            tracks[key] = load_tracked(p)
            cache[key] = file_metrics(tracks[key], cfg)
            given[key] = p
    names = [m.name for m in cache.values()]
    for key, m in cache.items():
        if names.count(m.name) > 1:  # out1/log.csv and out2/log.csv: show the path as given
            cache[key] = dataclasses.replace(m, name=str(given[key]))
    files = tuple(cache.values())
    gm = [group_metrics(n, [cache[Path(p).resolve()] for p in fs]) for n, fs in groups]
    if not groups and len(files) > 1:
        gm.append(group_metrics("all", files))
    return Analysis(
        files=files,
        groups=tuple(gm),
        percentile=cfg.spatial_percentile,
        tracks=tuple(tracks.values()),
    )


def format_table(a: Analysis) -> str:
    """Plain-text tables: per file, then per group (temporal cm, spatial mm)."""
    p = f"p{a.percentile:g}"
    out = io.StringIO()
    w = max([len(f.name) for f in a.files] + [len(g.name) for g in a.groups] + [4])
    out.write(
        "Mean absolute error (estimate - commanded), cm; spatial xy distance to the path, mm\n"
    )
    out.write(
        f"{'file':<{w}}  {'rows':>5}  {'X':>6} {'Y':>6} {'Z':>6}  {'mean':>6} {p:>6}"
        f"  {'lag':>9} {'xy after lag mm':>15}\n"
    )
    for f in a.files:
        lag = f"{f.lag_s:.2f} s" if f.lag_s is not None else f"{f.lag_rows} rows"
        out.write(
            f"{f.name:<{w}}  {f.rows:>5}  {100 * f.mean_abs_x_m:6.2f} {100 * f.mean_abs_y_m:6.2f} "
            f"{100 * f.mean_abs_z_m:6.2f}  {1000 * f.spatial_mean_m:6.1f} {1000 * f.spatial_p_m:6.1f}"
            f"  {lag:>9} {1000 * f.lag_xy_mean_m:15.1f}\n"
        )
    if a.groups:
        out.write("\nPer group: mean +- SD across files\n")
        out.write(f"{'group':<{w}}  {'n':>3}  {'X +- SD (cm)':>13} {'Y +- SD (cm)':>13} ")
        out.write(f"{'Z +- SD (cm)':>13}  {'spatial mm':>12} {p + ' mm':>8}\n")
        for g in a.groups:
            cells = " ".join(
                f"{100 * m:6.2f}+-{100 * s:4.2f}".rjust(13)
                for m, s in zip(g.mean_xyz_m, g.sd_xyz_m, strict=True)
            )
            out.write(
                f"{g.name:<{w}}  {len(g.files):>3}  {cells}  "
                f"{f'{1000 * g.spatial_mean_m:.1f}+-{1000 * g.spatial_sd_m:.1f}':>12} "
                f"{1000 * g.spatial_p_mean_m:8.1f}\n"
            )
    return out.getvalue()


CSV_HEADER = [
    "kind", "name", "n", "x_cm", "y_cm", "z_cm", "x_sd_cm", "y_sd_cm", "z_sd_cm",
    "spatial_mean_mm", "spatial_sd_mm", "spatial_p_mm", "spatial_max_mm",
    "lag_rows", "lag_s", "xy_after_lag_mm",
]  # fmt: skip


def to_csv_text(a: Analysis) -> str:
    """One row per file (kind ``file``) and per group (kind ``group``); cm and mm."""
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(CSV_HEADER)
    for f in a.files:
        wr.writerow(
            ["file", f.name, f.rows]
            + [f"{100 * v:.6f}" for v in (f.mean_abs_x_m, f.mean_abs_y_m, f.mean_abs_z_m)]
            + ["", "", ""]
            + [f"{1000 * f.spatial_mean_m:.4f}", "", f"{1000 * f.spatial_p_m:.4f}"]
            + [f"{1000 * f.spatial_max_m:.4f}", f.lag_rows]
            + ["" if f.lag_s is None else f"{f.lag_s:.3f}", f"{1000 * f.lag_xy_mean_m:.4f}"]
        )
    for g in a.groups:
        wr.writerow(
            ["group", g.name, len(g.files)]
            + [f"{100 * v:.6f}" for v in g.mean_xyz_m]
            + [f"{100 * v:.6f}" for v in g.sd_xyz_m]
            + [f"{1000 * g.spatial_mean_m:.4f}", f"{1000 * g.spatial_sd_m:.4f}"]
            + [f"{1000 * g.spatial_p_mean_m:.4f}", "", "", "", ""]
        )
    return buf.getvalue()


def to_json_text(a: Analysis) -> str:
    """Everything in metres, as JSON."""
    return json.dumps(
        {
            "units": "m",
            "spatial_percentile": a.percentile,
            "files": [asdict(f) for f in a.files],
            "groups": [asdict(g) for g in a.groups],
        },
        indent=2,
    )
