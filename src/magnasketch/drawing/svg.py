"""Read any SVG into polylines with vpype/svgelements, after a safety and sanity pre-scan.

The pre-scan refuses DTD entity declarations (entity bombs, external entities: nothing is expanded
or fetched), reports XML syntax errors with their position, and counts ``<text>`` elements, which
are not drawn (vpype ignores them). Coordinates come back in CSS pixels (1/96 inch), y down.
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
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


def read_svg_polylines(
    path: Path, drawable_m: tuple[float, float], curve_tol_m: float, notes: list[str]
) -> list[np.ndarray]:
    """Polylines (px, y down) of every visible drawable element; notes get what was skipped.

    Curves are cut so that, once scaled to fill ``drawable_m``, no segment is longer than
    ``curve_tol_m``.
    """
    import vpype as vp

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
    n_text = tags.get("text", 0)
    if n_text:
        notes.append(
            f"{n_text} <text> element(s) not drawn: convert text to paths (Inkscape: Path > "
            "Object to Path) or use the text: input"
        )
    if tags.get("image"):
        notes.append(
            f"{tags['image']} embedded <image> element(s) not drawn: give the image file itself "
            "as INPUT to trace it"
        )
    if tags.get("clipPath") or tags.get("mask"):
        notes.append("clip paths and masks are ignored: clipped shapes are drawn whole")
    fixed = _symbols_into_defs(root)
    page = _page_px(root)
    q = 1.0
    if page is not None:
        m_per_px = min(drawable_m[0] / page[0], drawable_m[1] / page[1])
        q = max(curve_tol_m / m_per_px, 1e-6 * max(page))
    lines = _read(vp, path, q, fixed)
    if lines:
        allp = np.concatenate(lines)
        ext = float(np.ptp(allp, axis=0).max()) if len(allp) > 1 else 0.0
        want = ext * curve_tol_m / max(min(drawable_m), 1e-9)
        if np.isfinite(ext) and ext > 0 and want < q / 4:
            lines = _read(vp, path, want, fixed)  # content much smaller than the page: finer curves
    if not lines:
        more = " (its text is not drawn, see above)" if n_text else ""
        raise UserError(
            f"{path} has nothing drawable{more}: it needs visible paths, lines or shapes"
        )
    return lines


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())[:200]


def _symbols_into_defs(root: ET.Element) -> str | None:
    """svgelements draws a ``<symbol>`` outside ``<defs>`` where it stands (it should only be
    drawn through ``<use>``): move such symbols into a ``<defs>``. Returns the fixed document,
    or None when nothing needed fixing."""
    moves = [
        (parent, child)
        for parent in root.iter()
        if isinstance(parent.tag, str) and _local(parent.tag) != "defs"
        for child in list(parent)
        if isinstance(child.tag, str) and _local(child.tag) == "symbol"
    ]
    if not moves:
        return None
    defs = ET.SubElement(root, f"{{{SVG_NS}}}defs" if root.tag.startswith("{") else "defs")
    for parent, child in moves:
        parent.remove(child)
        defs.append(child)
    ET.register_namespace("", SVG_NS)
    ET.register_namespace("xlink", "http://www.w3.org/1999/xlink")
    return ET.tostring(root, encoding="unicode")


def _read(vp, path: Path, q: float, text: str | None = None) -> list[np.ndarray]:
    import io

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy quad round-off chatter on degenerate curves
            src = io.StringIO(text) if text is not None else str(path)
            lc, _, _ = vp.read_svg(src, quantization=q, crop=False)
    except UserError:
        raise
    except ET.ParseError as e:
        raise UserError(f"{path} is not well-formed XML ({e})") from None
    except Exception as e:  # noqa: BLE001  (svgelements raises many types on odd input)
        raise UserError(
            f"{path}: cannot interpret the SVG geometry ({type(e).__name__}: {_one_line(e)}); "
            "re-export it"
        ) from None
    out = []
    for line in lc:
        if len(line) == 0:
            continue
        out.append(np.column_stack([line.real, line.imag]).astype(np.float64))
    return out
