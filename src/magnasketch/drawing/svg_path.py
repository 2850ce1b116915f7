"""SVG geometry to polylines: path data (every command, arcs included) and the basic shapes.

Coordinates are the element's own user units, y down (no transform applied). Curves are cut so
that no segment is much longer than ``step`` (same units). Path data is read as a browser reads
it: up to the first error, what came before is kept.
"""

from __future__ import annotations

import math
import re

import numpy as np

_TOKEN = re.compile(r"[MmLlHhVvCcSsQqTtAaZz]|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_ARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}
_MAX_PIECES = 2000  # cap on the points one curve segment is cut into

Subpath = tuple[np.ndarray, bool]
"""One polyline (N, 2) and whether it is closed (its last point then equals its first)."""


def _pieces(length: float, step: float) -> int:
    if not (length > 0 and math.isfinite(length)):
        return 1
    return int(min(_MAX_PIECES, max(1, math.ceil(length / step))))


def _bezier(pts: list[tuple[float, float]], step: float, out: list) -> None:
    """Append the points of a quadratic or cubic Bezier curve (control points ``pts``) after
    the first to ``out``."""
    n = _pieces(sum(math.dist(p, q) for p, q in zip(pts, pts[1:], strict=False)), step)
    if len(pts) == 3:
        (x0, y0), (x1, y1), (x2, y2) = pts
        for i in range(1, n + 1):
            t = i / n
            s = 1.0 - t
            out.append((s * s * x0 + 2 * s * t * x1 + t * t * x2,
                        s * s * y0 + 2 * s * t * y1 + t * t * y2))  # fmt: skip
        return
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = pts
    for i in range(1, n + 1):
        t = i / n
        s = 1.0 - t
        a, b, c, d = s * s * s, 3 * s * s * t, 3 * s * t * t, t * t * t
        out.append((a * x0 + b * x1 + c * x2 + d * x3, a * y0 + b * y1 + c * y2 + d * y3))


def _arc(p0: tuple[float, float], rx: float, ry: float, phi_deg: float, large: bool,
         sweep: bool, p1: tuple[float, float], step: float, out: list) -> None:  # fmt: skip
    """Append the points of an elliptical arc (SVG endpoint parameterisation) after the first."""
    rx, ry = abs(rx), abs(ry)
    if rx == 0 or ry == 0 or p0 == p1:
        out.append(p1)
        return
    phi = math.radians(phi_deg % 360.0)
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = (p0[0] - p1[0]) / 2, (p0[1] - p1[1]) / 2
    x1 = c * dx + s * dy
    y1 = -s * dx + c * dy
    lam = (x1 / rx) ** 2 + (y1 / ry) ** 2
    if lam > 1:  # radii too small for the endpoints: scaled up (SVG's rule)
        rx, ry = rx * math.sqrt(lam), ry * math.sqrt(lam)
    num = rx * rx * ry * ry - rx * rx * y1 * y1 - ry * ry * x1 * x1
    den = rx * rx * y1 * y1 + ry * ry * x1 * x1
    k = math.sqrt(max(0.0, num / den)) if den > 0 else 0.0
    if large == sweep:
        k = -k
    cx1, cy1 = k * rx * y1 / ry, -k * ry * x1 / rx
    cx = c * cx1 - s * cy1 + (p0[0] + p1[0]) / 2
    cy = s * cx1 + c * cy1 + (p0[1] + p1[1]) / 2
    t0 = math.atan2((y1 - cy1) / ry, (x1 - cx1) / rx)
    t1 = math.atan2((-y1 - cy1) / ry, (-x1 - cx1) / rx)
    dt = t1 - t0
    if sweep and dt < 0:
        dt += 2 * math.pi
    elif not sweep and dt > 0:
        dt -= 2 * math.pi
    n = _pieces(abs(dt) * max(rx, ry), step)
    for i in range(1, n):
        t = t0 + dt * i / n
        ex, ey = rx * math.cos(t), ry * math.sin(t)
        out.append((c * ex - s * ey + cx, s * ex + c * ey + cy))
    out.append(p1)


def _flag(tokens: list[str], i: int) -> tuple[float, int]:
    """An arc flag at ``tokens[i]`` (flags may be written without separators: 'a1 1 0 011 1')."""
    t = tokens[i]
    if t in ("0", "1"):
        return float(t), i + 1
    if t[:1] in ("0", "1") and len(t) > 1 and t[1] not in ".eE":
        tokens[i] = t[1:]
        return float(t[0]), i
    raise ValueError(t)


def parse_path(d: str, step: float) -> list[Subpath]:
    """Subpaths of SVG path data ``d`` (user units, y down)."""
    tokens = _TOKEN.findall(d or "")
    out: list[Subpath] = []
    cur: list[tuple[float, float]] = []
    x = y = sx = sy = 0.0
    ctrl: tuple[float, float] | None = None  # last control point, for S and T
    last = ""
    i, cmd = 0, ""

    def finish(closed: bool) -> None:
        if len(cur) > 1 or (cur and closed):
            out.append((np.array(cur, float), closed))
        cur.clear()

    try:
        while i < len(tokens):
            t = tokens[i]
            if t.isalpha():
                cmd = t
                i += 1
                if cmd in "Zz":
                    if cur:
                        cur.append((sx, sy))
                        finish(True)
                    x, y = sx, sy
                    last, ctrl = "Z", None
                    continue
            elif not cmd or cmd in "Zz":
                break
            up = cmd.upper()
            n = _ARGS[up]
            if up == "A":
                a = [float(tokens[i]), float(tokens[i + 1]), float(tokens[i + 2])]
                f1, i = _flag(tokens, i + 3)
                f2, i = _flag(tokens, i)
                a += [f1, f2, float(tokens[i]), float(tokens[i + 1])]
                i += 2
            else:
                if i + n > len(tokens) or any(v.isalpha() for v in tokens[i : i + n]):
                    break
                a = [float(v) for v in tokens[i : i + n]]
                i += n
            bx, by = (x, y) if cmd.islower() else (0.0, 0.0)
            if up == "M":
                finish(False)
                x, y = bx + a[0], by + a[1]
                sx, sy = x, y
                cur.append((x, y))
                cmd = "l" if cmd == "m" else "L"  # further pairs are line-tos
                last, ctrl = "M", None
                continue
            if not cur:
                cur.append((x, y))
            if up == "L":
                x, y = bx + a[0], by + a[1]
                cur.append((x, y))
                ctrl = None
            elif up == "H":
                x = bx + a[0]
                cur.append((x, y))
                ctrl = None
            elif up == "V":
                y = by + a[0]
                cur.append((x, y))
                ctrl = None
            elif up in "CS":
                if up == "C":
                    c1 = (bx + a[0], by + a[1])
                    c2, new = (bx + a[2], by + a[3]), (bx + a[4], by + a[5])
                else:
                    c1 = (2 * x - ctrl[0], 2 * y - ctrl[1]) if ctrl and last in "CS" else (x, y)
                    c2, new = (bx + a[0], by + a[1]), (bx + a[2], by + a[3])
                _bezier([(x, y), c1, c2, new], step, cur)
                (x, y), ctrl = new, c2
            elif up in "QT":
                if up == "Q":
                    c1, new = (bx + a[0], by + a[1]), (bx + a[2], by + a[3])
                else:
                    c1 = (2 * x - ctrl[0], 2 * y - ctrl[1]) if ctrl and last in "QT" else (x, y)
                    new = (bx + a[0], by + a[1])
                _bezier([(x, y), c1, new], step, cur)
                (x, y), ctrl = new, c1
            else:  # arc
                new = (bx + a[5], by + a[6])
                _arc((x, y), a[0], a[1], a[2], bool(a[3]), bool(a[4]), new, step, cur)
                (x, y), ctrl = new, None
            last = up
    except (ValueError, IndexError):
        pass  # a browser draws the path up to its first error
    finish(False)
    return out


def _numbers(text: str | None) -> list[float]:
    return [float(x) for x in _TOKEN.findall(text or "") if not x.isalpha()]


def ellipse(cx: float, cy: float, rx: float, ry: float, step: float) -> np.ndarray:
    """Closed polyline of an axis-aligned ellipse, starting at its rightmost point."""
    n = max(8, _pieces(2 * math.pi * max(rx, ry), step))
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    pts = np.column_stack([cx + rx * np.cos(t), cy + ry * np.sin(t)])
    pts[-1] = pts[0]
    return pts


def rect(x: float, y: float, w: float, h: float, rx: float, ry: float, step: float) -> np.ndarray:
    """Closed polyline of a rectangle, corners rounded by (rx, ry) (already clamped)."""
    if rx <= 0 or ry <= 0:
        return np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h], [x, y]], float)
    n = max(2, _pieces(math.pi / 2 * max(rx, ry), step))
    t = np.linspace(0.0, math.pi / 2, n + 1)
    cs, sn = np.cos(t), np.sin(t)
    corners = [
        (x + w - rx + rx * sn, y + ry - ry * cs),  # top right
        (x + w - rx + rx * cs, y + h - ry + ry * sn),  # bottom right
        (x + rx - rx * sn, y + h - ry + ry * cs),  # bottom left
        (x + rx - rx * cs, y + ry - ry * sn),  # top left
    ]
    pts = np.vstack([np.column_stack(c) for c in corners])
    return np.vstack([pts, pts[:1]])


def shape_subpaths(tag: str, attr: dict[str, float | str | None], step: float) -> list[Subpath]:
    """Subpaths of a basic shape or path element; ``attr`` holds its geometry attributes,
    lengths already resolved to user units (floats), ``d`` and ``points`` as text."""

    def f(k: str) -> float:
        v = attr.get(k)
        return float(v) if isinstance(v, (int, float)) else 0.0

    if tag == "path":
        return parse_path(str(attr.get("d") or ""), step)
    if tag == "line":
        return [(np.array([[f("x1"), f("y1")], [f("x2"), f("y2")]]), False)]
    if tag in ("polyline", "polygon"):
        v = _numbers(str(attr.get("points") or ""))
        pts = np.array(v[: len(v) // 2 * 2], float).reshape(-1, 2)
        if len(pts) < 2:
            return []
        if tag == "polygon":
            return [(np.vstack([pts, pts[:1]]), True)]
        return [(pts, False)]
    if tag == "circle":
        r = f("r")
        return [(ellipse(f("cx"), f("cy"), r, r, step), True)] if r > 0 else []
    if tag == "ellipse":
        rx, ry = f("rx"), f("ry")
        if attr.get("rx") is None:
            rx = ry
        if attr.get("ry") is None:
            ry = rx
        return [(ellipse(f("cx"), f("cy"), rx, ry, step), True)] if rx > 0 and ry > 0 else []
    if tag == "rect":
        w, h = f("width"), f("height")
        if not (w > 0 and h > 0):
            return []
        rx, ry = attr.get("rx"), attr.get("ry")
        rxf = float(rx) if isinstance(rx, float) else None
        ryf = float(ry) if isinstance(ry, float) else None
        rxf = ryf if rxf is None else rxf
        ryf = rxf if ryf is None else ryf
        rxf = min(max(rxf or 0.0, 0.0), w / 2)
        ryf = min(max(ryf or 0.0, 0.0), h / 2)
        return [(rect(f("x"), f("y"), w, h, rxf, ryf, step), True)]
    return []
