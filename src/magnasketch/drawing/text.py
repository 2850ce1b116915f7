"""Text to strokes: a Hershey single-stroke font, or (``skeleton`` mode, the paper's route) text
rendered to an image and skeletonised. ``\\n`` (a real newline or the two characters) breaks lines.

Hershey fonts hold only ASCII. An accented Latin letter (é, ü, Å, ç, ő, ...) is drawn as its base
letter from the Hershey font plus its accents, drawn as single strokes above it (a cedilla or an
ogonek below). Any other character the font lacks (ß, ø, ł, €, ✓, ...) is drawn from the fallback
font, DejaVu Sans (shipped with matplotlib), rendered and skeletonised at the Hershey cap height;
the notes say which. A character neither has is refused in one line that names it.
"""

from __future__ import annotations

import functools
import unicodedata
from pathlib import Path

import numpy as np

from magnasketch.errors import UserError

RENDER_PX = 160  # skeleton mode: font size of the rendered text image
_FALLBACK_PX = 120  # fallback glyphs are rendered at this size (px) before skeletonising
_MARK_H = 4.0  # height of an accent mark, Hershey units (futural's cap height is 21)
_MARK_GAP = 2.0  # gap between a letter's top and its accent, Hershey units


def _lines(text: str) -> list[str]:
    return text.replace("\\n", "\n").split("\n")


def _arc(cx: float, cy: float, rx: float, ry: float, a0: float, a1: float, n: int = 9):  # noqa: ANN202
    t = np.linspace(np.radians(a0), np.radians(a1), n)
    return np.column_stack([cx + rx * np.cos(t), cy + ry * np.sin(t)])


def _mark(code: int, cx: float, yb: float, base: float) -> list[np.ndarray] | None:
    """Strokes of the combining mark ``code`` centred on ``cx`` above ``yb`` (the bottom of the
    mark, y down), or below ``base`` for the cedilla and ogonek; None if it is not known."""
    h = _MARK_H
    top = yb - h
    P = np.array  # noqa: N806
    dot = 0.6
    marks = {
        0x0300: [P([(cx - 1.5, top), (cx + 1.5, yb)])],  # grave
        0x0301: [P([(cx - 1.5, yb), (cx + 1.5, top)])],  # acute
        0x0302: [P([(cx - 3, yb), (cx, top), (cx + 3, yb)])],  # circumflex
        0x0303: [  # tilde
            np.column_stack(
                [
                    cx + np.linspace(-3.5, 3.5, 13),
                    yb - h / 2 - 1.2 * np.sin(np.linspace(0, 2 * np.pi, 13)),
                ]
            )
        ],
        0x0304: [P([(cx - 3, yb - h / 2), (cx + 3, yb - h / 2)])],  # macron
        0x0306: [_arc(cx, top + 1, 3, 2.5, 180, 0)[::-1]],  # breve
        0x0307: [_arc(cx, yb - h / 2, dot, dot, 0, 360)],  # dot above
        0x0308: [
            _arc(cx - 2, yb - h / 2, dot, dot, 0, 360),
            _arc(cx + 2, yb - h / 2, dot, dot, 0, 360),
        ],  # diaeresis  # fmt: skip
        0x030A: [_arc(cx, yb - h / 2, 1.7, 1.7, 0, 360, 13)],  # ring above
        0x030B: [
            P([(cx - 3, yb), (cx - 1, top)]),
            P([(cx + 1, yb), (cx + 3, top)]),
        ],  # double acute
        0x030C: [P([(cx - 3, top), (cx, yb), (cx + 3, top)])],  # caron
        0x0327: [
            P(
                [
                    (cx, base),
                    (cx, base + 2),
                    (cx + 2, base + 3.2),
                    (cx, base + 5),
                    (cx - 1.5, base + 4.6),
                ]
            )
        ],  # cedilla
        0x0328: [_arc(cx + 2, base + 2.5, 2, 2.5, -90, -270)],  # ogonek
    }
    return marks.get(code)


@functools.cache
def _fallback_font_path() -> Path:
    import matplotlib

    return Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"


@functools.cache
def _fallback_cmap() -> frozenset[int]:
    from fontTools.ttLib import TTFont

    with TTFont(_fallback_font_path(), lazy=True) as f:
        return frozenset(f.getBestCmap())


def _fallback_glyph(c: str, cap: float) -> tuple[list[np.ndarray], float]:
    """Skeleton strokes of ``c`` in DejaVu Sans, in Hershey units (x from 0, y down, baseline
    at 0), scaled so its capitals are ``cap`` high; and its advance width."""
    from PIL import Image, ImageDraw, ImageFont

    from magnasketch.drawing.raster import mask_strokes

    f = ImageFont.truetype(str(_fallback_font_path()), _FALLBACK_PX)
    k = cap / (0.729 * _FALLBACK_PX)  # DejaVu Sans's capitals are 0.729 em high
    pad = _FALLBACK_PX // 2
    size = (int(f.getlength(c)) + 2 * pad, 2 * _FALLBACK_PX + 2 * pad)
    im = Image.new("L", size, 255)
    ImageDraw.Draw(im).text((pad, pad + _FALLBACK_PX), c, font=f, fill=0, anchor="ls")
    ink = np.asarray(im) < 128
    advance = f.getlength(c) * k
    if not ink.any():
        return [], advance
    strokes = mask_strokes(ink, what=f"character {c!r}")
    return [(s - (pad, pad + _FALLBACK_PX)) * k for s in strokes], advance


def _drop_dot(glyph_strokes: list, xheight: float) -> list:  # noqa: ANN001
    """An i or j without its dot (the strokes wholly above the x-height), to carry an accent."""
    return [s for s in glyph_strokes if max(y for _, y in s) >= xheight]


def hershey_strokes(text: str, font: str, notes: list[str]) -> tuple[list[np.ndarray], float]:
    """Strokes in font units (y down) and the font's cap height in those units.

    Characters outside the font are composed (base letter + accents) or taken from the fallback
    font, as the module docstring says; ``notes`` tells which came from the fallback font.
    UserError names any character that neither can draw.
    """
    from HersheyFonts import HersheyFonts

    hf = HersheyFonts()
    if font not in hf.default_font_names:
        raise UserError(
            f"unknown Hershey font {font!r}: choose one of {', '.join(hf.default_font_names)}"
        )
    hf.load_default_font(font)
    glyphs = hf.all_glyphs
    opts = hf.render_options
    cap = float(opts["base_line"] - opts["cap_line"])
    base = float(opts["base_line"])
    xh = glyphs["x"].draw_box[0][1] if "x" in glyphs else opts["cap_line"] / 2
    line_step = 1.6 * cap
    out: list[np.ndarray] = []
    fallback: set[str] = set()
    missing: set[str] = set()

    def put(g, x0: float, dy: float, strokes=None) -> float:  # noqa: ANN001
        for st in g.strokes if strokes is None else strokes:
            a = np.asarray(st, dtype=np.float64).reshape(-1, 2)
            if len(a):
                out.append(a + (x0 - g.left_offset, dy))
        return x0 + g.char_width

    for row, line in enumerate(_lines(text)):
        x, dy = 0.0, row * line_step
        for c in line:
            if c in glyphs:
                x = put(glyphs[c], x, dy)
                continue
            if c.isspace():
                x += glyphs[" "].char_width if " " in glyphs else cap / 2
                continue
            parts = unicodedata.normalize("NFD", c)
            marks = [ord(m) for m in parts[1:]]
            if parts[0] in glyphs and marks and all(_mark(m, 0, 0, 0) for m in marks):
                g = glyphs[parts[0]]
                (gx0, gy0), (gx1, _) = g.draw_box
                above = [m for m in marks if m not in (0x0327, 0x0328)]
                strokes = _drop_dot(g.strokes, xh) if parts[0] in "ij" and above else None
                top = xh if strokes is not None else gy0
                cx = x - g.left_offset + (gx0 + gx1) / 2
                for i, m in enumerate(marks):
                    yb = top - _MARK_GAP - i * (_MARK_H + 1)
                    shift = (gx1 - gx0) / 2 - 2 if m == 0x0328 else 0.0
                    out.extend(s + (0.0, dy) for s in _mark(m, cx + shift, yb, base) or [])
                x = put(g, x, dy, strokes)
                continue
            if ord(c) in _fallback_cmap():
                strokes, adv = _fallback_glyph(c, cap)
                out.extend(s + (x, base + dy) for s in strokes)
                x += adv
                fallback.add(c)
                continue
            missing.add(c)
    if missing:
        raise UserError(
            f"no font here can draw {' '.join(repr(c) for c in sorted(missing))} (neither Hershey "
            f"{font} nor the fallback DejaVu Sans): remove those characters or use --text-mode "
            "skeleton with --font FILE.ttf that has them"
        )
    if fallback:
        notes.append(
            f"font {font} has no glyph for {' '.join(repr(c) for c in sorted(fallback))}: drawn "
            "from the fallback font DejaVu Sans (skeletonised)"
        )
    if not out:
        raise UserError(
            f"text {text!r} has no glyphs font {font} can draw: use letters, digits or punctuation"
        )
    return out, cap


def _font_cmap(f) -> frozenset[int] | None:  # noqa: ANN001
    """The code points a Pillow FreeType font maps, None when its file cannot be read."""
    import io

    from fontTools.ttLib import TTFont

    src = f.path
    try:
        if isinstance(src, io.BytesIO):
            src = io.BytesIO(src.getvalue())
        with TTFont(src, lazy=True, fontNumber=0) as t:
            return frozenset(t.getBestCmap())
    except Exception:  # noqa: BLE001  (a font fontTools cannot parse: no check, as before)
        return None


def skeleton_text_strokes(
    text: str, font: str | None, notes: list[str], **raster_options: object
) -> list[np.ndarray]:
    """Strokes (pixels, y down) of ``text`` rendered with a TrueType font and skeletonised.

    UserError names the characters the font lacks (they would render as empty boxes)."""
    from PIL import Image, ImageDraw, ImageFont

    from magnasketch.drawing.raster import mask_strokes

    if font and Path(font).suffix.lower() in (".ttf", ".otf"):
        try:
            f = ImageFont.truetype(font, RENDER_PX)
        except OSError:
            raise UserError(f"cannot load font file {font}") from None
    else:
        if font and font != "futural":
            notes.append(f"skeleton mode needs a .ttf/.otf font file; {font!r} ignored")
        f = ImageFont.load_default(size=RENDER_PX)
    body = "\n".join(_lines(text))
    if not body.strip():
        raise UserError("text is empty: give some characters after 'text:'")
    cmap = _font_cmap(f)
    lacking = sorted(
        {c for c in body if not c.isspace() and cmap is not None and ord(c) not in cmap}
    )
    if lacking:
        name = Path(font).name if font and Path(font).suffix else "the default font"
        raise UserError(
            f"{name} has no glyph for {' '.join(repr(c) for c in lacking)}: use --text-mode hershey "
            "(accents and a fallback font) or --font FILE.ttf that has them"
        )
    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), body, font=f)
    pad = RENDER_PX // 4
    im = Image.new("L", (x1 - x0 + 2 * pad, y1 - y0 + 2 * pad), 255)
    ImageDraw.Draw(im).multiline_text((pad - x0, pad - y0), body, font=f, fill=0)
    ink = np.asarray(im) < 128
    if not ink.any():
        raise UserError(f"text {text!r} renders to nothing: use visible characters")
    return mask_strokes(ink, what=f"text {text!r}", **raster_options)  # type: ignore[arg-type]
