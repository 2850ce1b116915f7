"""Board and drawing-input settings (owned by the drawing stage)."""

from __future__ import annotations

from dataclasses import dataclass

from magnasketch.config.fields import fld


@dataclass(frozen=True)
class BoardConfig:
    """The drawable area. Board frame: origin at the board centre, x right, y up, metres."""

    width_m: float = fld(0.40, "m", "drawable width of the board")
    height_m: float = fld(0.30, "m", "drawable height of the board")
    margin_m: float = fld(0.02, "m", "margin kept free on every side")


@dataclass(frozen=True)
class DrawingConfig:
    """Turning inputs into ordered strokes."""

    simplify_tolerance_m: float = fld(0.0, "m", "polyline simplification tolerance (0 = off)")
    min_stroke_length_m: float = fld(0.0, "m", "drop strokes shorter than this (0 = keep all)")
    merge_tolerance_m: float = fld(0.0005, "m", "join strokes whose ends are this close")
    start_xy_m: tuple[float, float] = fld(
        (0.0, 0.0), "m", "pen-up start point (take-off position), board frame"
    )
    order: str = fld("2opt", "", "stroke ordering: '2opt' (greedy then 2-opt), 'greedy', 'none'")
    order_max_passes: int = fld(50, "1", "cap on 2-opt improvement passes over all strokes")
    fit: str = fld(
        "auto",
        "",
        "'contain' scales to the drawable area, 'shrink' keeps native size unless too big, "
        "'none' keeps native size; 'auto' = shrink for shapes, contain otherwise",
    )
    rotate_deg: float = fld(0.0, "deg", "rotate the input counter-clockwise before fitting")
    curve_tolerance_m: float = fld(
        0.0002, "m", "SVG curves are cut into segments no longer than this (on the board)"
    )
    image_threshold: float = fld(
        -1.0, "0..255", "ink threshold on grey level (-1 = Otsu, automatic)"
    )
    image_invert: bool = fld(
        False, "", "treat light pixels as ink (auto-detected when threshold is auto)"
    )
    image_skeleton: str = fld(
        "zhang", "", "skeleton method: 'zhang' (Zhang-Suen, the paper) or 'lee'"
    )
    image_spur_px: float = fld(
        -1.0, "px", "prune skeleton spurs shorter than this (-1 = 1.5x the stroke width)"
    )
    image_min_blob_px: int = fld(4, "px", "ignore ink blobs with fewer pixels (noise)")
    image_smooth_px: float = fld(
        0.7, "px", "simplify skeleton staircases with this tolerance (pixels)"
    )
    image_dpi: float = fld(96.0, "1/in", "native image resolution for fit 'none'/'shrink'")
    hatch_spacing_m: float = fld(
        0.0, "m", "hatch filled SVG shapes and image regions with lines this far apart (0 = off)"
    )
    hatch_angle_deg: float = fld(45.0, "deg", "hatch line angle, counter-clockwise from +x")
    occlude: bool = fld(
        False, "", "SVG hidden-line removal: later filled shapes hide what they cover"
    )
    simplify_detail: bool = fld(
        True, "", "SVG: drop duplicates and detail finer than the ink width (sim.ink_width_m)"
    )
    image_regions: bool = fld(
        True, "", "images: draw filled regions by their outline, not their skeleton"
    )
    image_fill_width_m: float = fld(
        0.004, "m", "images: a blob wider than this on the board may be a filled region"
    )
    image_fill_shape: float = fld(
        3.0, "1", "images: ... and is one if its area is under this many times its width squared"
    )
    image_drop_border_lines: bool = fld(
        True, "", "images: drop long thin lines touching the border (page frame, ruler)"
    )
    text_font: str = fld("futural", "", "Hershey single-stroke font for text: inputs")
    text_mode: str = fld(
        "hershey", "", "'hershey' (single-stroke font) or 'skeleton' (paper's route)"
    )
    text_height_m: float = fld(0.05, "m", "cap height of text at native size (fit 'none'/'shrink')")
    points_split_factor: float = fld(
        4.0, "1", "point lists: a gap over this many median spacings starts a new stroke"
    )
    points_y_down: bool = fld(True, "", "point lists are in SVG pixel units with y down")
    points_lift_z_m: float = fld(
        0.002, "m", "point lists with a z column: rows higher than this are pen-up moves"
    )
    points_close_factor: float = fld(
        2.0, "1", "close a point-list stroke whose ends are within this many median spacings"
    )
    max_abs_coordinate: float = fld(
        1e9, "input units", "refuse inputs with coordinates beyond this"
    )
