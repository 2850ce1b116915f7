"""Drawing input: SVG, images, text, point lists and shapes to ordered strokes on the board."""

from magnasketch.drawing.model import Drawing

__all__ = ["Drawing"]
