"""Refine's per-flight record, the printed table and ``OUT/refine/summary.csv``."""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from magnasketch.fileio import atomic_write_text
from magnasketch.flight.run import json_default
from magnasketch.refine.contact import ContactCheck

SUMMARY_COLUMNS = [
    "flight", "status", "aborted", "learned", "tip_error_mean_mm", "tip_error_p95_mm",
    "observed", "log_ink_aligned_mean_mm", "log_ink_coverage", "contact", "reason",
]  # fmt: skip
"""summary.csv: the estimate-based tip error (what the learning sees and minimises), whether the
flight was learned from (it became the best so far), whether it landed early; ``log_ink_*`` are
the flight's metrics.json (the true ink on a simulator, the estimate on a real drone);
``contact``: the stylus contact check's line (:mod:`magnasketch.refine.contact`)."""


@dataclass
class FlightRecord:
    """One refine flight. Errors in m (NaN if not measured)."""

    flight: int
    status: str
    reason: str = ""
    aborted: bool = False
    learned: bool = False
    tip_error_mean_m: float = math.nan
    tip_error_p95_m: float = math.nan
    observed: float = 0.0
    """Share of the ink samples the log covered."""
    metrics: dict[str, Any] | None = None
    contact: ContactCheck | None = None
    """Did the stylus touch and lift where planned (None without a log)."""

    def row(self) -> list[str]:
        """The summary.csv row."""
        m = self.metrics or {}

        def mm(v: object) -> str:
            return (
                f"{float(v) * 1e3:.3f}" if isinstance(v, int | float) and math.isfinite(v) else ""
            )

        cov = m.get("aligned_coverage")
        return [
            str(self.flight), self.status, str(int(self.aborted)), str(int(self.learned)),
            mm(self.tip_error_mean_m), mm(self.tip_error_p95_m), f"{self.observed:.3f}",
            mm(m.get("aligned_spatial_error_mean_m")),
            f"{cov:.4f}" if isinstance(cov, int | float) else "",
            self.contact.line() if self.contact else "", self.reason,
        ]  # fmt: skip


def write_summary(path: Path, records: list[FlightRecord]) -> None:
    """summary.csv (atomic)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    for r in records:
        w.writerow(r.row())
    atomic_write_text(path, buf.getvalue())


def table_lines(records: list[FlightRecord], best: int | None) -> list[str]:
    """The per-flight table as printed."""
    lines = [
        "flight  tip error mean / p95 (mm, estimate)  learned  aborted  status",
    ]
    for r in records:
        err = (f"{r.tip_error_mean_m * 1e3:6.2f} / {r.tip_error_p95_m * 1e3:6.2f}"
               if math.isfinite(r.tip_error_mean_m) else "     - /      -")  # fmt: skip
        mark = " *" if r.flight == best else "  "
        why = f" ({r.reason})" if r.reason else ""
        lines.append(
            f"{r.flight:>4}{mark}  {err:<36} {'yes' if r.learned else 'no':<8} "
            f"{'yes' if r.aborted else 'no':<8} {r.status}{why}"
        )
    if best is not None:
        lines.append("* the best flight: its setpoints are kept")
    return lines


def add_to_metrics(folder: Path, record: FlightRecord) -> dict[str, Any] | None:
    """Add refine's keys to the flight's metrics.json (``refine_*``, m); its metrics, or None."""
    f = folder / "metrics.json"
    try:
        m = json.loads(f.read_text()) if f.is_file() else {}
    except (OSError, ValueError):
        m = {}
    m.update({
        "refine_flight": record.flight,
        "refine_estimated_tip_error_mean_m": record.tip_error_mean_m,
        "refine_estimated_tip_error_p95_m": record.tip_error_p95_m,
        "refine_observed_ink_samples": record.observed,
        "refine_learned": record.learned,
        "refine_aborted": record.aborted,
        **(record.contact.metrics() if record.contact else {}),
    })  # fmt: skip
    atomic_write_text(f, json.dumps(m, indent=2, default=json_default) + "\n")
    return m
