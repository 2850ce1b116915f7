"""Planning: ordered strokes to a timed reference with pen lifts."""
