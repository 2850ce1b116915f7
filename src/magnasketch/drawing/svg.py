"""Read any SVG into polylines with vpype/svgelements, after a safety and sanity pre-scan.

The pre-scan refuses DTD entity declarations (entity bombs, external entities: nothing is expanded
or fetched), reports XML syntax errors with their position, turns font-relative lengths (em, ex)
into pixels (CSS default: 1em = 16 px, 1ex = 8 px) and counts what cannot be drawn.
Coordinates come back in CSS pixels (1/96 inch), y down.

Fill policy: a shape with a visible stroke draws its stroke's centreline, once; a fill-only shape
(including SVG's default black fill) draws its outline, except where that outline lies under a
stroke of another shape (within the larger of its stroke width and the ink width), so an
outline that a coloured fill shares with a line drawn over it (OpenMoji's colour and line layers)
is drawn once. A shape with neither fill nor stroke is invisible and not drawn. ``<text>`` is
drawn in the Hershey single-stroke font at its place and size (:mod:`svg_text`). Images,
filters, gradients (their shapes' outlines are drawn), masks and clip paths are named in one note.
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.errors import UserError

PX_M = 0.0254 / 96.0  # one CSS pixel in metres
SVG_NS = "http://www.w3.org/2000/svg"
_ENTITY = re.compile(rb"<!\s*ENTITY", re.IGNORECASE)
_DOCTYPE_SUBSET = re.compile(rb"<!DOCTYPE[^>\[]*\[", re.IGNORECASE)


def safe_parse_xml(path: Path, data: bytes) -> ET.Element:
    """Parse XML bytes refusing entity declarations; UserError on malformed input."""
    if _ENTITY.search(data) or _DOCTYPE_SUBSET.search(data):
        raise UserError(
            f"{path} declares XML entities (a DOCTYPE internal subset): refused because entities "
            "can expand without bound or fetch external files; remove the <!DOCTYPE ...[...]> block"
        )
    try:
        return ET.fromstring(data)
    except ET.ParseError as e:
        raise UserError(
            f"{path} is not well-formed XML ({e}): the file is truncated or not an SVG; "
            "re-export it from your editor"
        ) from None
    except (LookupError, ValueError) as e:  # unknown encoding declared, bad bytes for it
        raise UserError(
            f"{path}: cannot decode the XML ({_one_line(e)}); save it as UTF-8"
        ) from None


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _page_px(root: ET.Element) -> tuple[float, float] | None:
    """Page size in px from width/height (or the viewBox), None when unknown."""
    import svgelements

    vb = root.get("viewBox")
    vbwh = None
    if vb:
        try:
            v = [float(x) for x in re.split(r"[\s,]+", vb.strip())]
            if len(v) == 4 and 0 < v[2] < 1e12 and 0 < v[3] < 1e12:
                vbwh = (v[2], v[3])
        except ValueError:
            vbwh = None
    out = []
    for key, i in (("width", 0), ("height", 1)):
        raw = root.get(key)
        val = None
        if raw and "%" not in raw:
            try:
                val = float(svgelements.Length(raw).value(ppi=96.0))
            except (ValueError, TypeError, AttributeError):
                val = None
        if val is None and vbwh is not None:
            val = vbwh[i]
        out.append(val)
    if out[0] is None or out[1] is None or not (0 < out[0] < 1e12 and 0 < out[1] < 1e12):
        return None
    return float(out[0]), float(out[1])


_FONT_RELATIVE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(r?em|ex)\s*$")
_LENGTH_ATTRS = ("width", "height", "x", "y", "x1", "y1", "x2", "y2", "cx", "cy", "r", "rx", "ry",
                 "stroke-width", "font-size")  # fmt: skip
EM_PX = 16.0  # CSS initial font-size: what 1em means where no font-size is set


def _font_relative_to_px(root: ET.Element) -> bool:
    """Rewrite em/rem/ex lengths as px (1em = the root's font-size in px, else 16 px; 1ex =
    half an em, as browsers approximate it); True if anything changed. svgelements cannot
    resolve em or ex in a width or height (it raises an empty ValueError)."""
    em = EM_PX
    fs = _FONT_RELATIVE.match(root.get("font-size") or "")
    if root.get("font-size") and not fs:
        try:
            em = float(str(root.get("font-size")).removesuffix("px"))
        except ValueError:
            em = EM_PX
    changed = False
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        for key in _LENGTH_ATTRS:
            m = _FONT_RELATIVE.match(el.get(key) or "")
            if m:
                k = 0.5 if m[2] == "ex" else 1.0
                el.set(key, f"{float(m[1]) * em * k:.6g}px")
                changed = True
    return changed


def _unsupported(root: ET.Element, tags: dict[str, int]) -> list[str]:
    """What in the document is not drawn (or not as a browser shows it), one phrase each."""
    n_filter = n_url_fill = 0
    for el in root.iter():
        if not isinstance(el.tag, str) or _local(el.tag) in ("filter", "defs"):
            continue
        style = (el.get("style") or "").replace(" ", "")
        if el.get("filter") or "filter:url(" in style:
            n_filter += 1
        if (el.get("fill") or "").startswith("url(") or "fill:url(" in style:
            n_url_fill += 1
    out = []
    if tags.get("image"):
        out.append(f"{tags['image']} embedded <image> (give the image file itself as INPUT to trace it)")
    if n_filter:
        out.append(f"filter effects (blur, shadow) on {n_filter} element(s): drawn as sharp outlines")
    if n_url_fill:
        out.append(f"gradient or pattern fills on {n_url_fill} element(s): only their outlines are drawn")
    if tags.get("clipPath") or tags.get("mask"):
        out.append("clip paths and masks: clipped shapes are drawn whole")
    return out


def read_svg_polylines(
    path: Path,
    drawable_m: tuple[float, float],
    curve_tol_m: float,
    notes: list[str],
    font: str = "futural",
    ink_width_m: float = 0.001,
) -> list[np.ndarray]:
    """Polylines (px, y down) of every visible drawable element, by the fill policy of the module
    docstring; ``notes`` gets one line naming what is not drawn and one on the text drawn.

    Curves are cut so that, once scaled to fill ``drawable_m``, no segment is longer than
    ``curve_tol_m``. ``font``: the Hershey font for ``<text>`` (futural if not a Hershey name).
    ``ink_width_m``: the line the stylus draws, the least distance at which a fill outline counts
    as lying under a stroke.
    """
    import vpype as vp

    from magnasketch.drawing.svg_text import flatten_text_elements, svg_text_strokes

    try:
        data = path.read_bytes()
    except OSError as e:
        raise UserError(f"cannot read {path}: {e.strerror}") from None
    root = safe_parse_xml(path, data)
    if root.tag not in ("svg", f"{{{SVG_NS}}}svg"):
        raise UserError(f"{path} is XML but not an SVG (root element <{_local(root.tag)}>)")
    tags: dict[str, int] = {}
    for el in root.iter():
        if isinstance(el.tag, str):
            tags[_local(el.tag)] = tags.get(_local(el.tag), 0) + 1
    skipped = _unsupported(root, tags)
    changed = _symbols_into_defs(root)
    changed = _font_relative_to_px(root) or changed
    n_text = flatten_text_elements(root) if tags.get("text") else 0
    doc = _serialise(root) if changed or tags.get("text") else None
    page = _page_px(root)
    q = 1.0
    m_per_px = None
    if page is not None:
        m_per_px = min(drawable_m[0] / page[0], drawable_m[1] / page[1])
        q = max(curve_tol_m / m_per_px, 1e-6 * max(page))
    shapes = _read(vp, path, q, doc)
    if shapes.lines:
        allp = np.concatenate(shapes.lines)
        ext = float(np.ptp(allp, axis=0).max()) if len(allp) > 1 else 0.0
        want = ext * curve_tol_m / max(min(drawable_m), 1e-9)
        if np.isfinite(ext) and ext > 0 and want < q / 4:
            shapes = _read(vp, path, want, doc)  # content much smaller than the page: finer curves
    text_lines: list[np.ndarray] = []
    if n_text:
        from HersheyFonts import HersheyFonts

        hershey = font if font in HersheyFonts().default_font_names else "futural"
        text_lines, drawn = svg_text_strokes(doc or "", hershey, notes)
        if drawn:
            notes.append(
                f"{len(drawn)} <text> element(s) drawn in the single-stroke font {hershey} at "
                "their place and size (a text's tspans are joined into one line)"
            )
    lines = shapes.resolve(ink_width_m / m_per_px if m_per_px else 0.0, skipped) + text_lines
    if skipped:
        notes.append("not drawn: " + "; ".join(skipped))
    if not lines:
        why = f" ({'; '.join(skipped)})" if skipped else ""
        raise UserError(
            f"{path} has nothing drawable{why}: it needs visible paths, lines, shapes or text"
        )
    return lines


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())[:200]


def _serialise(root: ET.Element) -> str:
    ET.register_namespace("", SVG_NS)
    ET.register_namespace("xlink", "http://www.w3.org/1999/xlink")
    return ET.tostring(root, encoding="unicode")


def _symbols_into_defs(root: ET.Element) -> bool:
    """svgelements draws a ``<symbol>`` outside ``<defs>`` where it stands (it should only be
    drawn through ``<use>``): move such symbols into a ``<defs>``. True if any moved."""
    moves = [
        (parent, child)
        for parent in root.iter()
        if isinstance(parent.tag, str) and _local(parent.tag) != "defs"
        for child in list(parent)
        if isinstance(child.tag, str) and _local(child.tag) == "symbol"
    ]
    if not moves:
        return False
    defs = ET.SubElement(root, f"{{{SVG_NS}}}defs" if root.tag.startswith("{") else "defs")
    for parent, child in moves:
        parent.remove(child)
        defs.append(child)
    return True


_NONE = (None, "none", "transparent")


@dataclass
class _Shapes:
    """The polylines read, by kind: ``stroked`` (centrelines, with the widest stroke in px),
    ``fill_only`` (outlines) and the number of invisible shapes left out."""

    stroked: list[np.ndarray]
    fill_only: list[np.ndarray]
    stroke_px: float
    invisible: int

    @property
    def lines(self) -> list[np.ndarray]:
        return self.stroked + self.fill_only

    def resolve(self, ink_px: float, skipped: list[str]) -> list[np.ndarray]:
        """The lines to draw: every stroke, and the fill outlines minus their parts that lie under
        a stroke (within the larger of the widest stroke and ``ink_px``); ``skipped`` gets the
        invisible shapes."""
        if self.invisible:
            skipped.append(f"{self.invisible} shape(s) with neither fill nor stroke (invisible)")
        fills = self.fill_only
        if self.stroked and fills:
            fills = drop_covered(fills, self.stroked, max(self.stroke_px, ink_px))
        return self.stroked + fills


def _resample(a: np.ndarray, step: float) -> np.ndarray:
    """``a`` with points added so that no segment is longer than ``step``."""
    d = np.diff(a, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(d[:, 0], d[:, 1]) / step).astype(np.int64))
    idx = np.repeat(np.arange(len(d)), n)
    frac = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([a[idx] + d[idx] * frac[:, None], a[-1:]])


def drop_covered(
    lines: list[np.ndarray], cover: list[np.ndarray], tol: float
) -> list[np.ndarray]:
    """``lines`` without their parts within ``tol`` of any line of ``cover`` (same units)."""
    from scipy.spatial import cKDTree

    from magnasketch.drawing.geometry import simplify

    if tol <= 0:
        return lines
    step = tol / 2
    tree = cKDTree(np.concatenate([_resample(c, step) for c in cover if len(c) > 1] or [cover[0]]))
    out: list[np.ndarray] = []
    for a in lines:
        if len(a) < 2:
            out.append(a)
            continue
        r = _resample(a, step)
        far = tree.query(r, distance_upper_bound=tol)[0] > tol
        if far.all():
            out.append(a)
            continue
        edges = np.flatnonzero(np.diff(np.r_[0, far.astype(np.int8), 0]))
        for i0, i1 in zip(edges[::2], edges[1::2], strict=True):
            run = r[i0:i1]
            if len(run) > 1 and float(np.hypot(*np.ptp(run, axis=0))) > tol:
                out.append(simplify(run, step / 4))
    return out


def _read(vp, path: Path, q: float, text: str | None = None) -> _Shapes:
    import io

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy quad round-off chatter on degenerate curves
            src = io.StringIO(text) if text is not None else str(path)
            doc = vp.read_svg_by_attributes(src, ["stroke", "fill", "stroke-width"],
                                            quantization=q, crop=False)  # fmt: skip
    except UserError:
        raise
    except ET.ParseError as e:
        raise UserError(f"{path} is not well-formed XML ({e})") from None
    except Exception as e:  # noqa: BLE001  (svgelements raises many types on odd input)
        what = f"{type(e).__name__}: {_one_line(e)}" if _one_line(e) else type(e).__name__
        raise UserError(
            f"{path}: cannot interpret the SVG geometry ({what}); open it in a browser to check "
            "it, and re-export it as plain SVG"
        ) from None
    shapes = _Shapes([], [], 0.0, 0)
    for layer in doc.layers.values():
        md = {**doc.metadata, **layer.metadata}  # vpype subtracts the <svg>-level values
        stroked = md.get("svg_stroke") not in _NONE
        filled = md.get("svg_fill", "black") not in _NONE
        lines = [np.column_stack([ln.real, ln.imag]).astype(np.float64) for ln in layer if len(ln)]
        if stroked:
            shapes.stroked.extend(lines)
            shapes.stroke_px = max(shapes.stroke_px, float(md.get("vp_pen_width", 0.0) or 0.0))
        elif filled:
            shapes.fill_only.extend(lines)
        else:
            shapes.invisible += len(lines)
    return shapes
