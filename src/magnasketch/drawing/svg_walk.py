"""Walk an SVG document as a browser paints it: every visible shape and text, in paint order,
in page coordinates (CSS px, y down, every transform, viewBox and nested viewport applied), with
the clip regions that apply to it (viewports of the root, nested ``<svg>`` and ``<symbol>``, and
``clip-path`` references), resolved later by :mod:`clip`.

``<use>`` is expanded where it stands (a ``<symbol>`` or ``<svg>`` it names gets its own
viewport, sized by the use's width and height); ``<symbol>``, ``<defs>``, ``<clipPath>``,
``<mask>``, ``<pattern>``, ``<marker>`` and gradients draw nothing themselves.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from magnasketch.drawing import svg_style as sty
from magnasketch.drawing.svg_path import shape_subpaths
from magnasketch.errors import UserError

SHAPES = {"path", "rect", "circle", "ellipse", "line", "polyline", "polygon"}
NOT_DRAWN = {"defs", "symbol", "clipPath", "mask", "pattern", "marker", "linearGradient",
             "radialGradient", "filter", "style", "title", "desc", "metadata", "script",
             "font", "font-face", "foreignObject", "image", "view", "cursor"}  # fmt: skip
GEOMETRY = ("x", "y", "width", "height", "rx", "ry", "cx", "cy", "r", "x1", "y1", "x2", "y2")
_GEOMETRY = frozenset(GEOMETRY)
_HORIZONTAL = frozenset(("x", "width", "cx", "rx", "x1", "x2"))
MAX_ELEMENTS = 1_000_000  # drawn elements, <use> copies included (nested uses multiply)
MAX_USE_DEPTH = 24
_URL = re.compile(r"url\(\s*['\"]?#([^'\")\s]+)['\"]?\s*\)")


@dataclass
class Item:
    """One painted element: its subpaths in page px (closed ones end where they start)."""

    lines: list[np.ndarray]
    closed: list[bool]
    filled: bool
    stroked: bool
    stroke_px: float  # stroke width in page px (0 if not stroked)
    fill_rule: str
    clips: tuple[int, ...]  # indices into Walker.scopes, all of which apply
    kind: str = "shape"  # "shape" or "text"
    bbox: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # page px, set by the walk


@dataclass
class Scope:
    """A clip region: a viewport rectangle (``rect`` = x, y, w, h) or a ``<clipPath>``
    (``element``), in the user space whose matrix to page px is ``ctm``."""

    ctm: np.ndarray
    rect: tuple[float, float, float, float] | None = None
    element: ET.Element | None = None
    bbox_units: bool = False
    style: dict = field(default_factory=dict)


class Walker:
    """Collects the :class:`Item` s and :class:`Scope` s of a document (see module docstring).

    ``step_px``: longest curve segment in page px; ``font``: Hershey font for ``<text>``;
    ``notes``: where the text drawing notes go.
    """

    def __init__(self, root: ET.Element, step_px: float, font: str, notes: list[str]) -> None:
        self.root = root
        self.ids = {i: el for el in root.iter() if (i := el.get("id")) is not None}
        self.css = sty.Css(root)
        self.step = step_px
        self.font = font
        self.notes = notes
        self.items: list[Item] = []
        self.scopes: list[Scope] = []
        self.invisible = 0
        self.texts: list[str] = []
        self.unclipped_refs = 0
        self._count = 0
        self._local: dict[int, tuple[np.ndarray, list[Item]]] = {}  # items still in user units

    def run(self, ctm: np.ndarray, clips: tuple[int, ...], vw: float, vh: float) -> None:
        """Walk the root's children (the root's own viewport already in ``ctm`` and ``clips``)."""
        style = sty.computed(self.root, "svg", dict(sty.ROOT_STYLE), self.css)
        if style.get("display") == "none":
            return
        for child in self.root:
            self.walk(child, ctm, style, clips, vw, vh, ())
        for m, items in self._local.values():  # to page px, one matrix product per transform
            lines = [ln for it in items for ln in it.lines]
            n = np.cumsum([len(ln) for ln in lines])
            allp = sty.apply(m, np.concatenate(lines))
            pts = iter(np.split(allp, n[:-1]))
            first = np.r_[0, n[:-1]][np.r_[0, np.cumsum([len(it.lines) for it in items])[:-1]]]
            lo, hi = np.minimum.reduceat(allp, first), np.maximum.reduceat(allp, first)
            for k, it in enumerate(items):
                it.lines = [next(pts) for _ in it.lines]
                it.bbox = (lo[k, 0], lo[k, 1], hi[k, 0], hi[k, 1])
        self._local.clear()

    def _ref(self, el: ET.Element) -> ET.Element | None:
        href = el.get("href") or el.get("{http://www.w3.org/1999/xlink}href") or ""
        return self.ids.get(href[1:]) if href.startswith("#") else None

    def walk(self, el: ET.Element, ctm: np.ndarray, parent: dict, clips: tuple[int, ...],
             vw: float, vh: float, uses: tuple[str, ...]) -> None:  # fmt: skip
        """Paint ``el`` and its children under ``ctm``, inheriting ``parent``'s style; ``vw``,
        ``vh``: the viewport size in user units (for percentages); ``uses``: the ids of the
        ``<use>`` elements being expanded (to stop reference cycles)."""
        tag = sty.local(el.tag)
        if not tag or tag in NOT_DRAWN:
            return
        self._count += 1
        if self._count > MAX_ELEMENTS:
            raise UserError(
                f"the SVG expands to over {MAX_ELEMENTS:,} elements (<use> inside <use>): "
                "simplify it in your editor (e.g. Inkscape: Edit > Clone > Unlink Clone)"
            )
        style = sty.computed(el, tag, parent, self.css)
        if style.get("display") == "none" or sty.opacity_zero(style.get("opacity")):
            return
        em = float(style.get("font-size", 16.0))
        tr = el.get("transform")
        if tr and tag != "svg":
            ctm = ctm @ sty.transform(tr)
        cp = style.get("clip-path")
        if cp and cp != "none":
            m = _URL.search(cp)
            ref = self.ids.get(m[1]) if m else None
            if ref is not None and sty.local(ref.tag) == "clipPath":
                units = ref.get("clipPathUnits") == "objectBoundingBox"
                self.scopes.append(Scope(ctm, element=ref, bbox_units=units, style=style))
                clips = (*clips, len(self.scopes) - 1)
            else:
                self.unclipped_refs += 1
        if tag == "svg":
            self._viewport(el, el, ctm, style, clips, vw, vh, uses, em)
        elif tag == "use":
            self._use(el, ctm, style, clips, vw, vh, uses, em)
        elif tag in SHAPES:
            self._shape(el, tag, ctm, style, clips, vw, vh, em)
        elif tag == "text":
            self._text(el, ctm, style, clips, vw, vh, em)
        elif tag == "switch":
            kids = [c for c in el if sty.local(c.tag) and sty.local(c.tag) not in NOT_DRAWN]
            if kids:
                self.walk(kids[0], ctm, style, clips, vw, vh, uses)
        else:  # g, a and unknown containers
            for child in el:
                self.walk(child, ctm, style, clips, vw, vh, uses)

    def _viewport(self, el: ET.Element, content: ET.Element, ctm: np.ndarray, style: dict,
                  clips: tuple[int, ...], vw: float, vh: float, uses: tuple[str, ...],
                  em: float, size: tuple[float | None, float | None] = (None, None),
                  at: tuple[float, float] = (0.0, 0.0)) -> None:  # fmt: skip
        """A nested ``<svg>`` (or a ``<symbol>`` through ``<use>``): its x, y, width and height
        (``size`` from the use overrides them) place ``content``'s viewBox, clipped to it
        unless ``overflow`` is visible."""
        x = sty.length(el.get("x"), vw, em) or 0.0
        y = sty.length(el.get("y"), vh, em) or 0.0
        if sty.local(el.tag) == "symbol":
            x, y = at
        w = size[0] if size[0] is not None else sty.length(el.get("width") or "100%", vw, em)
        h = size[1] if size[1] is not None else sty.length(el.get("height") or "100%", vh, em)
        if w is None or h is None or w <= 0 or h <= 0:
            return  # a zero-sized viewport draws nothing
        vb, (nvw, nvh) = sty.viewbox(content.get("viewBox"), content.get("preserveAspectRatio"), w, h)
        if style.get("overflow", "hidden") not in ("visible", "auto"):
            self.scopes.append(Scope(ctm, rect=(x, y, w, h)))
            clips = (*clips, len(self.scopes) - 1)
        inner = ctm @ sty.translate(x, y) @ vb
        for child in content:
            self.walk(child, inner, style, clips, nvw, nvh, uses)

    def _use(self, el: ET.Element, ctm: np.ndarray, style: dict, clips: tuple[int, ...],
             vw: float, vh: float, uses: tuple[str, ...], em: float) -> None:  # fmt: skip
        ref = self._ref(el)
        key = el.get("href") or el.get("{http://www.w3.org/1999/xlink}href") or ""
        if ref is None or key in uses or len(uses) >= MAX_USE_DEPTH or ref is el:
            return
        uses = (*uses, key)
        x = sty.length(el.get("x"), vw, em) or 0.0
        y = sty.length(el.get("y"), vh, em) or 0.0
        w = sty.length(el.get("width"), vw, em)
        h = sty.length(el.get("height"), vh, em)
        rtag = sty.local(ref.tag)
        if rtag in ("symbol", "svg"):
            rstyle = sty.computed(ref, rtag, style, self.css)
            if rstyle.get("display") == "none":
                return
            if rtag == "symbol":
                self._viewport(ref, ref, ctm, rstyle, clips, vw, vh, uses, em, (w, h), (x, y))
            else:
                self._viewport(ref, ref, ctm @ sty.translate(x, y), rstyle, clips, vw, vh,
                               uses, em, (w, h))  # fmt: skip
            return
        self.walk(ref, ctm @ sty.translate(x, y), style, clips, vw, vh, uses)

    def _geometry(self, el: ET.Element, vw: float, vh: float, em: float) -> dict:
        diag = math.hypot(vw, vh) / math.sqrt(2)
        out: dict[str, float | str | None] = {}
        for k, v in el.attrib.items():
            if k in _GEOMETRY:
                ref = vw if k in _HORIZONTAL else diag if k == "r" else vh
                out[k] = sty.length(v, ref, em)
            elif k == "d" or k == "points":
                out[k] = v
        return out

    def _shape(self, el: ET.Element, tag: str, ctm: np.ndarray, style: dict,
               clips: tuple[int, ...], vw: float, vh: float, em: float) -> None:  # fmt: skip
        if style.get("visibility") in ("hidden", "collapse"):
            return
        a, b, c, d = ctm[0, 0], ctm[0, 1], ctm[1, 0], ctm[1, 1]
        scale = math.sqrt(abs(float(a * d - b * c)))
        if not (scale > 0 and math.isfinite(scale)):
            return
        subs = shape_subpaths(tag, self._geometry(el, vw, vh, em), self.step / scale)
        if not subs:
            return
        filled, stroked, sw = self._paint(style, vw, vh, em)
        if not filled and not stroked:
            self.invisible += 1
            return
        item = Item([p for p, _ in subs], [c for _, c in subs], filled, stroked,
                    (sw or 0.0) * scale if stroked else 0.0,
                    str(style.get("fill-rule", "nonzero")), clips)  # fmt: skip
        self.items.append(item)
        self._local.setdefault(id(ctm), (ctm, []))[1].append(item)

    @staticmethod
    def _paint(style: dict, vw: float, vh: float, em: float) -> tuple[bool, bool, float]:
        """(filled, stroked, stroke width in user units) of a computed style, kept in it."""
        key = ("_paint", vw, vh, em)
        hit = style.get(key)
        if hit is not None:
            return hit
        filled = not sty.is_none(style.get("fill")) and not sty.opacity_zero(
            style.get("fill-opacity"))
        sw = sty.length(style.get("stroke-width", "1"), math.hypot(vw, vh) / math.sqrt(2), em)
        stroked = (not sty.is_none(style.get("stroke")) and sw is not None and sw > 0
                   and not sty.opacity_zero(style.get("stroke-opacity")))  # fmt: skip
        out = (filled, stroked, float(sw or 0.0))
        style[key] = out
        return out

    def _text(self, el: ET.Element, ctm: np.ndarray, style: dict, clips: tuple[int, ...],
              vw: float, vh: float, em: float) -> None:  # fmt: skip
        from magnasketch.drawing.svg_text import text_polylines

        text = " ".join("".join(el.itertext()).split())
        if not text or style.get("visibility") in ("hidden", "collapse"):
            return
        x = sty.length((el.get("x") or "0").replace(",", " ").split()[0], vw, em) or 0.0
        y = sty.length((el.get("y") or "0").replace(",", " ").split()[0], vh, em) or 0.0
        local = text_polylines(text, x, y, em, str(style.get("text-anchor", "start")),
                               self.font, self.notes)  # fmt: skip
        if local:
            item = Item(local, [False] * len(local), False, True, 0.0, "nonzero", clips,
                        kind="text")  # fmt: skip
            self.items.append(item)
            self._local.setdefault(id(ctm), (ctm, []))[1].append(item)
            self.texts.append(text)

    def clip_shapes(self, scope: Scope, extra: np.ndarray) -> list[tuple[list[np.ndarray], str]]:
        """The shapes of a ``<clipPath>`` scope as (closed rings in the scope's user space,
        clip rule); ``extra``: the matrix from the clip's units to that space (its
        objectBoundingBox mapping, or the identity)."""
        out: list[tuple[list[np.ndarray], str]] = []
        cp = scope.element
        if cp is None:
            return out
        base = extra @ sty.transform(cp.get("transform"))
        cstyle = sty.computed(cp, "clipPath", scope.style, self.css)

        def visit(el: ET.Element, m: np.ndarray, parent: dict, depth: int) -> None:
            tag = sty.local(el.tag)
            st = sty.computed(el, tag, parent, self.css)
            if depth > MAX_USE_DEPTH or st.get("display") == "none":
                return
            m = m @ sty.transform(el.get("transform"))
            if tag == "use":
                ref = self._ref(el)
                if ref is not None and sty.local(ref.tag) in SHAPES:
                    x = sty.length(el.get("x")) or 0.0
                    y = sty.length(el.get("y")) or 0.0
                    visit(ref, m @ sty.translate(x, y), st, depth + 1)
            elif tag in SHAPES and st.get("visibility") not in ("hidden", "collapse"):
                scale = math.sqrt(abs(float(np.linalg.det((scope.ctm @ m)[:2, :2]))))
                step = self.step / scale if scale > 0 else 1.0
                subs = shape_subpaths(tag, self._geometry(el, 100.0, 100.0, 16.0), step)
                rings = [sty.apply(m, p) for p, _ in subs if len(p) >= 3]
                if rings:
                    out.append((rings, str(st.get("clip-rule", "nonzero"))))

        for child in cp:
            visit(child, base, cstyle, 0)
        return out
