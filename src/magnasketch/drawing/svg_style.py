"""SVG styling for the walker: the CSS cascade (presentation attributes, ``<style>`` rules with
simple selectors, ``style`` attributes), inheritance, lengths in user units and transforms.

Lengths resolve to user units (CSS px when no viewBox scales them): 1in = 96, 1cm = 96/2.54,
1mm = 96/25.4, 1pt = 4/3, 1pc = 16, em = the font size, ex = half of it, % of a reference.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np

PROPS = ("fill", "stroke", "stroke-width", "fill-rule", "clip-rule", "visibility", "display",
         "opacity", "fill-opacity", "stroke-opacity", "color", "font-size", "text-anchor",
         "clip-path", "filter", "mask", "overflow")  # fmt: skip
INHERITED = ("fill", "stroke", "stroke-width", "fill-rule", "clip-rule", "visibility",
             "fill-opacity", "stroke-opacity", "color", "font-size", "text-anchor")  # fmt: skip
_PROPS = frozenset(PROPS)
_INHERITED = frozenset(INHERITED)
ROOT_STYLE = {"fill": "black", "stroke": "none", "stroke-width": "1", "fill-rule": "nonzero",
              "clip-rule": "nonzero", "visibility": "visible", "color": "black",
              "font-size": 16.0, "text-anchor": "start"}  # fmt: skip

_UNIT = {"": 1.0, "px": 1.0, "in": 96.0, "cm": 96 / 2.54, "mm": 96 / 25.4, "q": 96 / 101.6,
         "pt": 96 / 72, "pc": 16.0}  # fmt: skip
_LENGTH = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Z]*|%)\s*$")
_RULE = re.compile(r"([^{}@]+)\{([^{}]*)\}")
_SIMPLE = re.compile(r"(\*|[A-Za-z][\w-]*)?((?:[.#][\w-]+)*)")
_TRANSFORM = re.compile(r"(matrix|translate|scale|rotate|skewX|skewY)\s*\(([^)]*)\)")
_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def local(tag: object) -> str:
    """Tag name without its namespace ('' for comments and processing instructions)."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def length(v: object, ref: float = 0.0, em: float = 16.0) -> float | None:
    """A length in user units; ``ref``: what 100% is; None if ``v`` is not a length."""
    if v is None:
        return None
    if isinstance(v, (int, float)):
        return float(v)
    try:
        return float(v)
    except ValueError:
        pass
    m = _LENGTH.match(str(v))
    if not m:
        return None
    x, u = float(m[1]), m[2].lower()
    if u == "%":
        return x * ref / 100.0
    if u in ("em", "rem"):
        return x * em
    if u == "ex":
        return x * em / 2
    k = _UNIT.get(u)
    return x * k if k is not None else None


def parse_decls(text: str) -> dict[str, str]:
    """'a: b; c: d' to {'a': 'b', 'c': 'd'} ('!important' dropped)."""
    out = {}
    for part in text.split(";"):
        if ":" in part:
            k, v = part.split(":", 1)
            out[k.strip().lower()] = v.replace("!important", "").strip()
    return out


class Css:
    """The ``<style>`` rules of a document whose selectors are simple (``*``, ``tag``, ``.cls``,
    ``#id``, ``tag.cls``...); rules with other selectors are ignored."""

    def __init__(self, root: ET.Element) -> None:
        self.rules: list[tuple[tuple[int, int, int, int], str, set[str], str, dict]] = []
        self.cache: dict[tuple, tuple[dict, dict]] = {}  # computed styles, see computed()
        n = 0
        for el in root.iter():
            if local(el.tag) != "style":
                continue
            text = re.sub(r"/\*.*?\*/", "", "".join(el.itertext()), flags=re.S)
            for sels, body in _RULE.findall(text):
                decls = parse_decls(body)
                for sel in sels.split(","):
                    m = _SIMPLE.fullmatch(sel.strip())
                    if not m or not sel.strip():
                        continue
                    parts = re.findall(r"[.#][\w-]+", m[2] or "")
                    ids = [p[1:] for p in parts if p[0] == "#"]
                    classes = {p[1:] for p in parts if p[0] == "."}
                    tag = m[1] if m[1] not in (None, "*") else ""
                    spec = (len(ids), len(classes), int(bool(tag)), n)
                    self.rules.append((spec, tag, classes, ids[0] if ids else "", decls))
                    n += 1
        self.rules.sort(key=lambda r: r[0])

    def matching(self, el: ET.Element, tag: str) -> dict[str, str]:
        """Declarations of the rules matching ``el``, later and more specific ones winning."""
        out: dict[str, str] = {}
        if not self.rules:
            return out
        classes = set((el.get("class") or "").split())
        eid = el.get("id") or ""
        for _, rtag, rcls, rid, decls in self.rules:
            if (not rtag or rtag == tag) and rcls <= classes and (not rid or rid == eid):
                out.update(decls)
        return out


def computed(el: ET.Element, tag: str, parent: dict, css: Css) -> dict:
    """The style of ``el``: inherited values of ``parent``, then presentation attributes, CSS
    rules and the ``style`` attribute; font-size in user units (float), currentColor resolved."""
    own: dict[str, str] = {k: v for k, v in el.attrib.items() if k in _PROPS}
    if css.rules:
        own.update(css.matching(el, tag))
    st = el.get("style")
    if st:
        own.update({k: v for k, v in parse_decls(st).items() if k in PROPS})
    key = (id(parent), tuple(own.items()))
    hit = css.cache.get(key)
    if hit is not None and hit[0] is parent:
        return hit[1]
    out = {k: v for k, v in parent.items() if isinstance(k, str) and k in _INHERITED}
    for k, v in own.items():
        if v == "inherit":
            if k in parent:
                out[k] = parent[k]
            continue
        out[k] = v
    if "font-size" in own and own["font-size"] != "inherit":
        pf = float(parent.get("font-size", 16.0))
        fs = length(own["font-size"], pf, pf)
        out["font-size"] = fs if fs is not None and fs > 0 else pf
    for k in ("fill", "stroke"):
        if str(out.get(k, "")).strip().lower() == "currentcolor":
            out[k] = out.get("color", "black")
    if len(css.cache) > 4096:
        css.cache.clear()
    css.cache[key] = (parent, out)
    return out


def is_none(v: object) -> bool:
    """A fill or stroke that paints nothing."""
    return v is None or v == "none" or str(v).strip().lower() in ("none", "transparent", "")


def opacity_zero(v: object) -> bool:
    """An opacity that makes the paint invisible."""
    if v is None or v == "1":
        return False
    x = length(str(v).rstrip("%"))
    if x is None:
        return False
    return x <= 0


_IDENT = np.eye(3)
_CACHE: dict[str, np.ndarray] = {}


def transform(text: str | None) -> np.ndarray:
    """The 3 x 3 matrix of an SVG ``transform`` attribute (identity if absent or malformed)."""
    if not text:
        return _IDENT
    hit = _CACHE.get(text)
    if hit is not None:
        return hit
    m = np.eye(3)
    for name, args in _TRANSFORM.findall(text):
        a = [float(x) for x in _NUM.findall(args)]
        t = np.eye(3)
        if name == "matrix" and len(a) == 6:
            t[0, :] = a[0], a[2], a[4]
            t[1, :] = a[1], a[3], a[5]
        elif name == "translate" and a:
            t[0, 2], t[1, 2] = a[0], a[1] if len(a) > 1 else 0.0
        elif name == "scale" and a:
            t[0, 0], t[1, 1] = a[0], a[1] if len(a) > 1 else a[0]
        elif name == "rotate" and a:
            c, s = math.cos(math.radians(a[0])), math.sin(math.radians(a[0]))
            t[:2, :2] = [[c, -s], [s, c]]
            if len(a) >= 3:
                cx, cy = a[1], a[2]
                t[0, 2] = cx - c * cx + s * cy
                t[1, 2] = cy - s * cx - c * cy
        elif name == "skewX" and a:
            t[0, 1] = math.tan(math.radians(a[0]))
        elif name == "skewY" and a:
            t[1, 0] = math.tan(math.radians(a[0]))
        m = m @ t
    if len(_CACHE) < 10000:
        _CACHE[text] = m
    return m


def translate(x: float, y: float) -> np.ndarray:
    """Translation matrix."""
    t = np.eye(3)
    t[0, 2], t[1, 2] = x, y
    return t


def viewbox(vb: str | None, par: str | None, w: float, h: float) -> tuple[np.ndarray, tuple]:
    """Matrix from a viewBox to a w x h viewport at the origin, by preserveAspectRatio (align
    and meet or slice), and the viewBox size (or (w, h) when there is none or it is invalid)."""
    v = [float(x) for x in _NUM.findall(vb or "")]
    if len(v) != 4 or not (v[2] > 0 and v[3] > 0):
        return _IDENT, (w, h)
    x0, y0, vw, vh = v
    words = (par or "xMidYMid meet").replace("defer", "").split()
    align = words[0] if words else "xMidYMid"
    slice_ = len(words) > 1 and words[1] == "slice"
    sx, sy = w / vw, h / vh
    if align != "none":
        sx = sy = max(sx, sy) if slice_ else min(sx, sy)
    tx, ty = -x0 * sx, -y0 * sy
    if align != "none":
        ax = {"xMin": 0.0, "xMid": 0.5, "xMax": 1.0}.get(align[:4], 0.5)
        ay = {"YMin": 0.0, "YMid": 0.5, "YMax": 1.0}.get(align[4:], 0.5)
        tx += ax * (w - vw * sx)
        ty += ay * (h - vh * sy)
    m = np.eye(3)
    m[0, 0], m[1, 1], m[0, 2], m[1, 2] = sx, sy, tx, ty
    return m, (vw, vh)


def apply(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Points (N, 2) through the matrix ``m``."""
    return pts @ m[:2, :2].T + m[:2, 2]
