"""Parametric test shapes in metres, centred on the origin, y up.

``shape:figure8`` and ``shape:circle`` default to the paper's test shapes: a 0.45 x 0.225 m
figure-8 (x = -w/2 sin t, y = h/2 sin 2t, starting at the centre heading up-left, as
``f8_FD_newstart.csv``) and the 0.15 m radius circle the paper flew (``output_circleFD_4board``),
starting at the top and running clockwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from magnasketch.errors import UserError

_Params = dict[str, float]


def _figure8(p: _Params) -> list[np.ndarray]:
    t = np.linspace(0.0, 2 * math.pi, int(p["n"]) + 1)
    return [np.column_stack([-p["w"] / 2 * np.sin(t), p["h"] / 2 * np.sin(2 * t)])]


def _circle(p: _Params) -> list[np.ndarray]:
    t = np.linspace(0.0, 2 * math.pi, int(p["n"]) + 1)
    return [np.column_stack([p["r"] * np.sin(t), p["r"] * np.cos(t)])]


def _spiral(p: _Params) -> list[np.ndarray]:
    t = np.linspace(0.0, 1.0, int(p["n"]) + 1)
    r = p["r0"] + (p["r"] - p["r0"]) * t
    a = 2 * math.pi * p["turns"] * t
    return [np.column_stack([r * np.cos(a), r * np.sin(a)])]


def _star(p: _Params) -> list[np.ndarray]:
    k = int(p["points"])
    if k < 2:
        raise UserError("shape:star needs points >= 2")
    a = math.pi / 2 + np.arange(2 * k + 1) * math.pi / k
    r = np.where(np.arange(2 * k + 1) % 2 == 0, p["r"], p["r"] * p["inner"])
    return [np.column_stack([r * np.cos(a), r * np.sin(a)])]


def _lissajous(p: _Params) -> list[np.ndarray]:
    t = np.linspace(0.0, 2 * math.pi, int(p["n"]) + 1)
    x = p["w"] / 2 * np.sin(p["a"] * t + math.radians(p["phase_deg"]))
    y = p["h"] / 2 * np.sin(p["b"] * t)
    return [np.column_stack([x, y])]


def _rect(p: _Params) -> list[np.ndarray]:
    w, h = p["w"] / 2, p["h"] / 2
    return [np.array([[-w, h], [w, h], [w, -h], [-w, -h], [-w, h]])]


SHAPES: dict[str, tuple[Callable[[_Params], list[np.ndarray]], _Params, str]] = {
    "figure8": (_figure8, {"w": 0.45, "h": 0.225, "n": 1000}, "the paper's figure-8"),
    "circle": (_circle, {"r": 0.15, "n": 1000}, "the paper's circle"),
    "spiral": (_spiral, {"r": 0.12, "r0": 0.0, "turns": 5, "n": 2000}, "Archimedean spiral"),
    "star": (_star, {"r": 0.12, "inner": 0.4, "points": 5}, "star polygon"),
    "lissajous": (
        _lissajous,
        {"w": 0.30, "h": 0.20, "a": 3, "b": 2, "phase_deg": 90.0, "n": 2000},
        "Lissajous curve",
    ),
    "rect": (_rect, {"w": 0.30, "h": 0.20}, "rectangle"),
}


def shape_strokes(spec: str) -> list[np.ndarray]:
    """Strokes (m) for ``NAME[:k=v,...]`` (the part after ``shape:``)."""
    name, _, args = spec.partition(":")
    name = name.strip().lower()
    if name not in SHAPES:
        menu = "; ".join(
            f"{k} ({', '.join(f'{a}={v:g}' for a, v in d.items())})"
            for k, (_, d, _) in SHAPES.items()
        )
        raise UserError(f"unknown shape {name!r}: choose one of {menu}")
    fn, defaults, _ = SHAPES[name]
    params = dict(defaults)
    for item in filter(None, (a.strip() for a in args.split(","))):
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq or key not in defaults:
            raise UserError(
                f"shape:{name} takes {', '.join(f'{k}=' for k in defaults)}; got {item!r}"
            )
        try:
            v = float(val)
        except ValueError:
            raise UserError(f"shape:{name}: {key} must be a number, got {val!r}") from None
        if not math.isfinite(v) or abs(v) > 1e6:
            raise UserError(f"shape:{name}: {key} must be a finite, sensible number, got {val!r}")
        params[key] = v
    for key in ("w", "h", "r"):
        if key in params and params[key] <= 0:
            raise UserError(f"shape:{name}: {key} must be positive (metres)")
    if "n" in params and not 8 <= params["n"] <= 1e6:
        raise UserError(f"shape:{name}: n (points) must be between 8 and 1000000")
    return fn(params)
