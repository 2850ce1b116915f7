"""Drawing input: SVG, images, text, point lists and shapes to ordered strokes on the board.

Board frame: origin at the board centre, x right, y up, metres.

``load_drawing(spec, cfg, **options)`` recognises the input (svg.py: any SVG after a safety
pre-scan, walked as a browser paints it by svg_walk.py, cut at its clip regions by clip.py, drawn
by the fill policy of fills.py (hatch.py), simplified by complexity.py; raster.py + regions.py +
skelgraph.py: PNG/JPEG line art by skeleton graph, filled regions by outline; text.py:
Hershey single-stroke text or the paper's skeleton route; points.py: the paper's x,y point lists;
shapes.py: parametric test shapes), then placement.py fits it (y-down inputs flipped, rotation,
contain/shrink/none), ordering.py merges touching strokes and orders them (greedy + 2-opt +
Or-opt with stroke reversal, from the start point), and the result is a :class:`Drawing`.
strokes_svg.py writes and reads strokes.svg (board mm, order kept); preview.py draws the PNG.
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
