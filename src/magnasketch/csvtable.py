"""Reading numeric CSV tables with clear errors (header check, NaN/inf check, empty check)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from magnasketch.errors import UserError


def read_numeric_csv(
    path: str | Path, what: str = "file", header: bool = True
) -> tuple[list[str], np.ndarray]:
    """Read a CSV of numbers. Returns (column names, float array of shape (rows, columns)).

    Raises UserError for a missing/unreadable file, ragged rows, non-numbers, NaN/inf or no rows.
    Without a header the column names are ``c0, c1, ...``.
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{what} {p} not found: check the path")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise UserError(f"{what} {p} cannot be read as text: {e}") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
    if not rows:
        raise UserError(f"{what} {p} is empty: it needs at least one row of numbers")
    names: list[str]
    if header:
        names = [c.strip() for c in rows[0]]
        rows = rows[1:]
    else:
        names = [f"c{i}" for i in range(len(rows[0]))]
    if not rows:
        raise UserError(f"{what} {p} has a header but no rows of numbers")
    ncol = len(names)
    data = np.empty((len(rows), ncol))
    for i, r in enumerate(rows):
        if len(r) != ncol:
            raise UserError(
                f"{what} {p} line {i + 1 + header}: {len(r)} values where the header has {ncol}"
            )
        try:
            data[i] = [float(c) for c in r]
        except ValueError:
            raise UserError(f"{what} {p} line {i + 1 + header}: not a number in {r!r}") from None
    bad = ~np.isfinite(data)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise UserError(
            f"{what} {p} line {i + 1 + header}: column {names[j]!r} is {data[i, j]} (NaN or infinite)"
        )
    return names, data


def require_columns(names: list[str], wanted: list[str], what: str) -> list[int]:
    """Indices of ``wanted`` in ``names``, or a UserError listing what is missing."""
    missing = [w for w in wanted if w not in names]
    if missing:
        raise UserError(
            f"{what} lacks column(s) {', '.join(missing)}; expected header {','.join(wanted)}"
        )
    return [names.index(w) for w in wanted]


def format_csv(header: list[str], data: np.ndarray, fmt: str = "%.9g") -> str:
    """CSV text with ``header`` and one row per line of ``data``."""
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    np.savetxt(buf, np.atleast_2d(data), delimiter=",", fmt=fmt)
    return buf.getvalue()


def check_uniform_time(t: np.ndarray, what: str, rtol: float = 1e-3) -> float:
    """The sample period of ``t``, or a UserError if it is not uniform and increasing."""
    if len(t) < 2:
        raise UserError(f"{what} needs at least two rows")
    d = np.diff(t)
    dt = float(np.median(d))
    if dt <= 0 or np.max(np.abs(d - dt)) > rtol * dt + 1e-9:
        raise UserError(f"{what}: time column is not uniformly sampled; resample it at a fixed dt")
    return dt
