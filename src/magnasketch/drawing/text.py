"""Text to strokes: a Hershey single-stroke font, or (``skeleton`` mode, the paper's route) text
rendered to an image and skeletonised. ``\\n`` (a real newline or the two characters) breaks lines.
Characters the font lacks are reported in the notes, never dropped silently.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from magnasketch.errors import UserError

RENDER_PX = 160  # skeleton mode: font size of the rendered text image


def _lines(text: str) -> list[str]:
    return text.replace("\\n", "\n").split("\n")


def hershey_strokes(text: str, font: str, notes: list[str]) -> tuple[list[np.ndarray], float]:
    """Strokes in font units (y down) and the font's cap height in those units."""
    from HersheyFonts import HersheyFonts

    hf = HersheyFonts()
    if font not in hf.default_font_names:
        raise UserError(
            f"unknown Hershey font {font!r}: choose one of {', '.join(hf.default_font_names)}"
        )
    hf.load_default_font(font)
    glyphs = hf.all_glyphs
    missing = sorted({c for c in text.replace("\\n", "\n") if c not in glyphs and not c.isspace()})
    if missing:
        notes.append(
            f"font {font} has no glyph for {' '.join(repr(c) for c in missing)}: those characters "
            "are not drawn (try another --font or --text-mode skeleton)"
        )
    opts = hf.render_options
    cap = float(opts["base_line"] - opts["cap_line"])
    line_step = 1.6 * cap
    out: list[np.ndarray] = []
    for row, line in enumerate(_lines(text)):
        kept = "".join(c for c in line if c in glyphs or c == " ")
        for stroke in hf.strokes_for_text(kept):
            a = np.asarray(stroke, dtype=np.float64).reshape(-1, 2)
            if len(a):
                a[:, 1] += row * line_step
                out.append(a)
    if not out:
        raise UserError(
            f"text {text!r} has no glyphs font {font} can draw: use letters, digits or punctuation"
        )
    return out, cap


def skeleton_text_strokes(
    text: str, font: str | None, notes: list[str], **raster_options: object
) -> list[np.ndarray]:
    """Strokes (pixels, y down) of ``text`` rendered with a TrueType font and skeletonised."""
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
    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), body, font=f)
    pad = RENDER_PX // 4
    im = Image.new("L", (x1 - x0 + 2 * pad, y1 - y0 + 2 * pad), 255)
    ImageDraw.Draw(im).multiline_text((pad - x0, pad - y0), body, font=f, fill=0)
    ink = np.asarray(im) < 128
    if not ink.any():
        raise UserError(f"text {text!r} renders to nothing: use visible characters")
    return mask_strokes(ink, what=f"text {text!r}", **raster_options)  # type: ignore[arg-type]
