"""Drawing input: SVG, images, text, point lists and shapes to ordered strokes on the board.

Board frame: origin at the board centre, x right, y up, metres.
"""

from magnasketch.drawing.load import DrawOptions, load_drawing, load_drawing_notes
from magnasketch.drawing.model import Drawing
from magnasketch.drawing.preview import write_preview_png
from magnasketch.drawing.strokes_svg import read_strokes_svg, write_strokes_svg

__all__ = [
    "Drawing",
    "DrawOptions",
    "load_drawing",
    "load_drawing_notes",
    "read_strokes_svg",
    "write_preview_png",
    "write_strokes_svg",
]
