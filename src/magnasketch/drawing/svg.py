"""Read any SVG into polylines, after a safety and sanity pre-scan.

The pre-scan refuses DTD entity declarations (entity bombs, external entities: nothing is expanded
or fetched), reports XML syntax errors with their position, turns font-relative lengths (em, ex)
into pixels (CSS default: 1em = 16 px, 1ex = 8 px) and counts what cannot be drawn.
Coordinates come back in CSS pixels (1/96 inch), y down.

The document is walked as a browser paints it (:mod:`svg_walk`: CSS, transforms, viewBoxes,
nested ``<svg>`` and ``<symbol>`` viewports, ``<use>``), every line is cut at its clip region
(:mod:`clip`: the root viewport, nested viewports, ``clip-path``) and the fill policy of
:mod:`fills` decides what is drawn: a stroked shape its centreline once, a fill-only shape its
outline, optionally hatched, optionally hidden where later fills cover it. ``<text>`` is drawn
in the Hershey single-stroke font at its place and size (:mod:`svg_text`). Images, filters,
gradients (their shapes' outlines are drawn) and masks are named in one note.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import shapely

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
    if tags.get("mask"):
        out.append(f"{tags['mask']} mask(s): masked shapes are drawn unmasked")
    return out


def read_svg_polylines(
    path: Path,
    drawable_m: tuple[float, float],
    curve_tol_m: float,
    notes: list[str],
    font: str = "futural",
    ink_width_m: float = 0.001,
    hatch_m: float = 0.0,
    hatch_angle_deg: float = 45.0,
    occlude: bool = False,
    max_abs: float = 1e9,
    fit: str = "contain",
) -> list[np.ndarray]:
    """Polylines (px, y down) of every visible drawable element, by the fill policy of
    :mod:`fills`, cut at their clip regions; ``notes`` gets one line naming what is not drawn,
    one on the text drawn and one on the clipping, hatching and hidden lines.

    Curves are cut so that, once scaled to fill ``drawable_m``, no segment is longer than
    ``curve_tol_m``. ``font``: the Hershey font for ``<text>`` (futural if not a Hershey name).
    ``ink_width_m``: the line the stylus draws, the least distance at which a fill outline counts
    as lying under a stroke. ``hatch_m``: hatch filled shapes with lines this far apart on the
    board (0 = outlines only) at ``hatch_angle_deg``; ``occlude``: later fills hide earlier lines.
    ``max_abs``: refuse coordinates (px) beyond this, before any clipping. ``fit``: the fit the
    drawing will get (contain, shrink, none), for the board scale of ``hatch_m`` and the ink.
    """
    from HersheyFonts import HersheyFonts

    from magnasketch.drawing.fills import FillOptions, resolve
    from magnasketch.drawing.svg_style import viewbox
    from magnasketch.drawing.svg_walk import Scope, Walker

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
    if re.search(rb"\d\s*(r?em|ex)\b", data):
        _font_relative_to_px(root)
    page = _page_px(root)
    q = 1.0
    m_per_px = None
    if page is not None:
        m_per_px = min(drawable_m[0] / page[0], drawable_m[1] / page[1])
        q = max(curve_tol_m / m_per_px, 1e-6 * max(page))
    hershey = font if font in HersheyFonts().default_font_names else "futural"

    def walk(step: float, text_notes: list[str]) -> Walker:
        w = Walker(root, step, hershey, text_notes)
        if page is None:
            w.run(np.eye(3), (), 100.0, 100.0)
            return w
        m, (vw, vh) = viewbox(root.get("viewBox"), root.get("preserveAspectRatio"), *page)
        w.scopes.append(Scope(np.eye(3), rect=(0.0, 0.0, page[0], page[1])))
        w.run(m, (0,), vw, vh)
        return w

    with np.errstate(all="ignore"), _geometry_errors(path):
        text_notes: list[str] = []
        walker = walk(q, text_notes)
        if walker.items:
            allp = np.concatenate([ln for it in walker.items for ln in it.lines])
            ext = float(np.ptp(allp, axis=0).max()) if len(allp) > 1 else 0.0
            want = ext * curve_tol_m / max(min(drawable_m), 1e-9)
            if np.isfinite(ext) and ext > 0 and want < q / 4:  # content much smaller than the page
                text_notes = []
                walker = walk(want, text_notes)
                m_per_px = min(drawable_m) / ext if m_per_px is None else m_per_px
        if walker.items:
            _check_coordinates(path, walker.items, max_abs)
        k = _board_scale([ln for it in walker.items for ln in it.lines], drawable_m, fit)
        px = 1.0 / k if k else 0.0
        res = resolve(walker, FillOptions(0.0, hatch_angle_deg, occlude, ink_width_m * px))
        if hatch_m > 0 and res.lines:  # hatch at the scale of what is left to draw
            k = _board_scale(res.lines, drawable_m, fit) or k
            px = 1.0 / k if k else 0.0
            res = resolve(walker, FillOptions(hatch_m * px, hatch_angle_deg, occlude, ink_width_m * px))
    notes.extend(text_notes)
    if walker.texts:
        notes.append(
            f"{len(walker.texts)} <text> element(s) drawn in the single-stroke font {hershey} at "
            "their place and size (a text's tspans are joined into one line)"
        )
    if walker.invisible:
        skipped.append(f"{walker.invisible} shape(s) with neither fill nor stroke (invisible)")
    if walker.unclipped_refs:
        skipped.append(f"{walker.unclipped_refs} clip-path reference(s) to no <clipPath>: drawn unclipped")
    done = []
    if res.clipped:
        away = f", {res.clipped_away} of them entirely" if res.clipped_away else ""
        done.append(f"{res.clipped} element(s) cut at their clip path or viewport{away}, as a browser shows them")
    if res.hatched:
        done.append(f"{res.hatched} filled shape(s) hatched every {hatch_m * 1e3:g} mm at {hatch_angle_deg:g} deg")
    if res.occluded:
        done.append(f"{res.occluded} element(s) partly or wholly hidden by filled shapes drawn over them")
    if done:
        notes.append("; ".join(done))
    if skipped:
        notes.append("not drawn: " + "; ".join(skipped))
    lines = [ln for ln in res.lines if len(ln)]
    if not lines:
        why = f" ({'; '.join(skipped)})" if skipped else ""
        if res.clipped_away:
            why = f" (its {res.clipped_away} element(s) lie outside their clip region or viewport)"
        raise UserError(
            f"{path} has nothing drawable{why}: it needs visible paths, lines, shapes or text"
        )
    return lines


def _board_scale(lines: list[np.ndarray], drawable_m: tuple[float, float], fit: str) -> float | None:
    """Metres on the board per px of ``lines`` once fitted (None if they have no extent)."""
    if not lines:
        return None
    allp = np.concatenate(lines)
    w, h = np.ptp(allp, axis=0) if len(allp) > 1 else (0.0, 0.0)
    if not (np.isfinite([w, h]).all() and max(w, h) > 0):
        return PX_M if fit in ("none", "shrink") else None
    contain = min(drawable_m[0] / w if w > 0 else np.inf, drawable_m[1] / h if h > 0 else np.inf)
    return {"none": PX_M, "shrink": min(PX_M, contain)}.get(fit, contain)


@contextmanager
def _geometry_errors(path: Path) -> Iterator[None]:
    """Turn the numeric failures of odd geometry into one UserError line."""
    try:
        yield
    except UserError:
        raise
    except (ValueError, FloatingPointError, OverflowError, ArithmeticError, RecursionError,
            np.linalg.LinAlgError, shapely.errors.ShapelyError) as e:  # fmt: skip
        raise UserError(
            f"{path}: cannot interpret the SVG geometry ({type(e).__name__}: {_one_line(e)}); "
            "open it in a browser to check it, and re-export it as plain SVG"
        ) from None


def _check_coordinates(path: Path, items: list, max_abs: float) -> None:
    """UserError if any coordinate is not finite or beyond ``max_abs`` (as clean_strokes)."""
    from magnasketch.drawing.geometry import clean_strokes

    allp = np.concatenate([ln for it in items for ln in it.lines])
    if not np.isfinite(allp).all() or np.abs(allp).max() > max_abs:
        clean_strokes([allp], str(path), max_abs)  # raises the one-line error


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())[:200]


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
