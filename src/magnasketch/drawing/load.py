"""One entry point from any input spec to a fitted, merged, ordered Drawing on the board."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magnasketch.config import Config
from magnasketch.drawing.model import Drawing
from magnasketch.errors import UserError

IMAGE_EXT = {".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".webp"}
POINTS_EXT = {".csv", ".txt", ".tsv"}


@dataclass(frozen=True)
class DrawOptions:
    """Every knob of the stroke pipeline; defaults come from ``cfg.board`` and ``cfg.drawing``.

    Lengths in metres on the board unless the name says px; see DrawingConfig for meanings.
    """

    board_size_m: tuple[float, float]
    margin_m: float
    fit: str
    rotate_deg: float
    start_m: tuple[float, float]
    order: str
    order_max_passes: int
    merge_tolerance_m: float
    simplify_tolerance_m: float
    min_stroke_length_m: float
    curve_tolerance_m: float
    threshold: float
    invert: bool
    skeleton: str
    spur_px: float
    min_blob_px: int
    smooth_px: float
    image_dpi: float
    font: str
    text_mode: str
    text_height_m: float
    split_factor: float
    close_factor: float
    points_y_down: bool
    points_lift_z_m: float
    max_abs_coordinate: float
    hatch_m: float = 0.0
    hatch_angle_deg: float = 45.0
    occlude: bool = False
    image_regions: bool = True
    image_fill_width_m: float = 0.004
    image_fill_shape: float = 3.0
    drop_border_lines: bool = True
    dedupe: bool = True

    @classmethod
    def from_config(cls, cfg: Config, **overrides: object) -> DrawOptions:
        """Options from the configuration, then ``overrides`` (unknown names are refused)."""
        d, b = cfg.drawing, cfg.board
        base = cls(
            board_size_m=(b.width_m, b.height_m),
            margin_m=b.margin_m,
            fit=d.fit,
            rotate_deg=d.rotate_deg,
            start_m=tuple(d.start_xy_m),  # type: ignore[arg-type]
            order=d.order,
            order_max_passes=d.order_max_passes,
            merge_tolerance_m=d.merge_tolerance_m,
            simplify_tolerance_m=d.simplify_tolerance_m,
            min_stroke_length_m=d.min_stroke_length_m,
            curve_tolerance_m=d.curve_tolerance_m,
            threshold=d.image_threshold,
            invert=d.image_invert,
            skeleton=d.image_skeleton,
            spur_px=d.image_spur_px,
            min_blob_px=d.image_min_blob_px,
            smooth_px=d.image_smooth_px,
            image_dpi=d.image_dpi,
            font=d.text_font,
            text_mode=d.text_mode,
            text_height_m=d.text_height_m,
            split_factor=d.points_split_factor,
            close_factor=d.points_close_factor,
            points_y_down=d.points_y_down,
            points_lift_z_m=d.points_lift_z_m,
            max_abs_coordinate=d.max_abs_coordinate,
            hatch_m=d.hatch_spacing_m,
            hatch_angle_deg=d.hatch_angle_deg,
            occlude=d.occlude,
            image_regions=d.image_regions,
            image_fill_width_m=d.image_fill_width_m,
            image_fill_shape=d.image_fill_shape,
            drop_border_lines=d.image_drop_border_lines,
            dedupe=d.simplify_detail,
        )
        names = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(overrides) - names)
        if bad:
            raise UserError(
                f"unknown drawing option(s) {', '.join(bad)}; known: {', '.join(sorted(names))}"
            )
        opts = dataclasses.replace(base, **{k: v for k, v in overrides.items() if v is not None})
        opts.check()
        return opts

    def check(self) -> None:
        """Refuse impossible settings with a one-line reason."""
        W, H = self.board_size_m
        if not (np.isfinite([W, H]).all() and W > 0 and H > 0):
            raise UserError(f"board size must be positive, got {W!r} x {H!r} m")
        if not 0 <= self.margin_m < min(W, H) / 2:
            raise UserError(f"margin {self.margin_m!r} m must be >= 0 and leave a drawable area")
        if self.fit not in ("auto", "contain", "shrink", "none"):
            raise UserError(f"fit must be auto, contain, shrink or none, got {self.fit!r}")
        if self.text_mode not in ("hershey", "skeleton"):
            raise UserError(f"text mode must be hershey or skeleton, got {self.text_mode!r}")
        if self.skeleton not in ("zhang", "lee"):
            raise UserError(f"skeleton method must be zhang or lee, got {self.skeleton!r}")
        if self.order not in ("2opt", "greedy", "none"):
            raise UserError(f"stroke order must be 2opt, greedy or none, got {self.order!r}")
        if not self.curve_tolerance_m > 0:
            raise UserError("curve tolerance must be positive (m)")
        if not (np.isfinite(self.hatch_angle_deg)):
            raise UserError(f"hatch angle must be a number of degrees, got {self.hatch_angle_deg!r}")
        if self.hatch_m > 0 and self.hatch_m < 2e-4:
            raise UserError(
                f"hatch spacing {self.hatch_m * 1e3:g} mm is finer than 0.2 mm: give --hatch 0.2mm or more (a few mm is usual)"
            )
        if not self.image_fill_shape > 0:
            raise UserError(f"image fill shape factor must be positive, got {self.image_fill_shape!r}")
        for name in ("merge_tolerance_m", "simplify_tolerance_m", "min_stroke_length_m",
                     "hatch_m", "image_fill_width_m"):  # fmt: skip
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise UserError(f"{name} must be a non-negative number of metres, got {v!r}")


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def example_path(name: str) -> Path:
    """Path of a bundled example drawing, e.g. ``cat`` -> .../examples/cat.svg."""
    drawings = [p for p in EXAMPLES.glob("*") if p.suffix.lower() in (".svg", ".csv", ".png")]
    found = sorted(p for p in drawings if p.stem == name)
    if not found:
        have = sorted({p.stem for p in drawings})
        raise UserError(f"unknown example {name!r}: choose one of {', '.join(have)}")
    return found[0]


def _kind(spec: str) -> tuple[str, Path | str]:
    if spec.startswith("text:"):
        return "text", spec[5:]
    if spec.startswith("shape:"):
        return "shape", spec[6:]
    if spec.startswith("example:"):
        spec = str(example_path(spec[8:]))
    p = Path(spec)
    if not p.exists():
        raise UserError(
            f"input {spec!r} not found: give an SVG, PNG/JPEG or x,y CSV file, 'text:Hello', "
            "'example:cat' or 'shape:NAME' (figure8, circle, spiral, star, lissajous, rect)"
        )
    if p.is_dir():
        raise UserError(f"input {spec!r} is a folder: give a file")
    try:
        with p.open("rb") as fh:
            head = fh.read(2048)
    except OSError as e:
        raise UserError(f"cannot read {p}: {e.strerror}") from None
    ext = p.suffix.lower()
    if head.startswith(b"\x89PNG") or head.startswith(b"\xff\xd8\xff") or ext in IMAGE_EXT:
        return "image", p
    stripped = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if ext in (".svg", ".xml") or stripped.startswith(b"<"):
        from magnasketch.drawing.strokes_svg import is_strokes_svg

        return ("strokes" if is_strokes_svg(head) else "svg"), p
    if ext in POINTS_EXT:
        return "points", p
    raise UserError(
        f"{p}: unknown file type {ext or '(no extension)'}: use .svg, .png, .jpg or a .csv of x,y points"
    )


def _image(
    path: Path, o: DrawOptions, drawable_m: tuple[float, float], ink_m: float, notes: list[str]
) -> list[np.ndarray]:
    """Strokes (px, y down) of an image: line art by skeleton, filled regions by outline (see
    :mod:`regions`), with the board lengths of ``o`` turned into pixels at the scale the fit
    will give."""
    from magnasketch.drawing.raster import ink_mask, load_grey
    from magnasketch.drawing.regions import RegionOptions, image_lines

    ink = ink_mask(load_grey(path), o.threshold, o.invert, str(path))
    h, w = ink.shape
    native = 0.0254 / o.image_dpi
    contain = min(drawable_m[0] / w, drawable_m[1] / h)
    m_px = {"none": native, "shrink": min(native, contain)}.get(o.fit, contain)
    ropts = RegionOptions(
        regions=o.image_regions,
        fill_width_px=max(o.image_fill_width_m, ink_m) / m_px,
        fill_shape=o.image_fill_shape,
        drop_border=o.drop_border_lines,
    )
    fills: list = []
    lines = image_lines(ink, ropts, notes, o.skeleton, o.spur_px, o.min_blob_px, o.smooth_px,
                        str(path), fills)  # fmt: skip
    if o.hatch_m > 0 and fills:  # hatch at the scale the strokes will be fitted at
        from magnasketch.drawing.hatch import hatch_lines

        span = np.ptp(np.concatenate(lines), axis=0)
        if o.fit not in ("none", "shrink") and span.min() > 0:
            m_px = min(drawable_m[0] / span[0], drawable_m[1] / span[1])
        elif o.fit == "shrink" and span.min() > 0:
            m_px = min(native, drawable_m[0] / span[0], drawable_m[1] / span[1])
        for poly in fills:
            lines += hatch_lines(poly, o.hatch_m / m_px, -o.hatch_angle_deg)
        notes.append(f"the filled regions are hatched every {o.hatch_m * 1e3:g} mm at {o.hatch_angle_deg:g} deg")
    return lines


def load_drawing_notes(spec: str, cfg: Config, **options: object) -> tuple[Drawing, list[str]]:
    """Like :func:`load_drawing`, also returning notes for the user (skipped text, missing
    glyphs, shapes scaled to fit)."""
    from magnasketch.drawing import geometry, ordering, placement

    o = DrawOptions.from_config(cfg, **options)
    notes: list[str] = []
    kind, arg = _kind(spec)
    if kind == "strokes":
        from magnasketch.drawing.strokes_svg import read_strokes_svg

        return read_strokes_svg(arg), notes
    aw = o.board_size_m[0] - 2 * o.margin_m
    ah = o.board_size_m[1] - 2 * o.margin_m
    what = spec if len(spec) < 60 else spec[:57] + "..."
    fit = o.fit
    if kind == "shape":
        from magnasketch.drawing.shapes import shape_strokes

        raw, y_down, mpu = shape_strokes(str(arg)), False, 1.0
        fit = "shrink" if fit == "auto" else fit
    elif kind == "svg":
        from magnasketch.drawing.svg import PX_M, read_svg_polylines

        raw = read_svg_polylines(
            Path(arg), (aw, ah), o.curve_tolerance_m, notes, font=o.font,
            ink_width_m=cfg.sim.ink_width_m, hatch_m=o.hatch_m, hatch_angle_deg=o.hatch_angle_deg,
            occlude=o.occlude, max_abs=o.max_abs_coordinate,
            fit="contain" if o.fit == "auto" else o.fit,
        )  # fmt: skip
        y_down, mpu = True, PX_M
    elif kind == "image":
        raw = _image(Path(arg), o, (aw, ah), cfg.sim.ink_width_m, notes)
        y_down, mpu = True, 0.0254 / o.image_dpi
    elif kind == "points":
        from magnasketch.drawing.points import point_list

        pl = point_list(
            Path(arg),
            o.split_factor,
            o.close_factor,
            o.points_y_down,
            o.max_abs_coordinate,
            o.points_lift_z_m,
        )
        raw, y_down, mpu = pl.strokes, pl.y_down, pl.metres_per_unit
    else:
        text = str(arg)
        if not text.strip():
            raise UserError("text is empty: write the words after 'text:', e.g. text:Hello")
        if o.text_mode == "hershey":
            from magnasketch.drawing.text import hershey_strokes

            raw, cap = hershey_strokes(text, o.font, notes)
            y_down, mpu = True, o.text_height_m / cap
        else:
            from magnasketch.drawing.text import RENDER_PX, skeleton_text_strokes

            raw = skeleton_text_strokes(
                text, o.font, notes, method=o.skeleton, spur_px=o.spur_px, smooth_px=o.smooth_px
            )
            # the default font's capitals are about 0.7 of its size in pixels
            y_down, mpu = True, o.text_height_m / (0.7 * RENDER_PX)
    fit = "contain" if fit == "auto" else fit
    strokes = geometry.clean_strokes(raw, what, o.max_abs_coordinate)
    if not strokes:
        raise UserError(f"{what} has nothing to draw")
    strokes = placement.fit_to_board(
        strokes,
        o.board_size_m,
        o.margin_m,
        y_down=y_down,
        metres_per_unit=mpu,
        fit=fit,
        rotate_deg=o.rotate_deg,
        notes=notes,
        what=what,
    )
    if kind == "svg" and o.dedupe:  # before merging: a path drawn twice would merge with itself
        from magnasketch.drawing.complexity import simplify_detail

        simp = simplify_detail(strokes, cfg.sim.ink_width_m)
        strokes = simp.strokes
        if (line := simp.note(cfg.sim.ink_width_m)) is not None:
            notes.append(line)
    strokes = ordering.merge_strokes(strokes, o.merge_tolerance_m)
    if o.simplify_tolerance_m > 0:
        strokes = [geometry.simplify(s, o.simplify_tolerance_m) for s in strokes]
    n_before = len(strokes)
    strokes = geometry.drop_short(strokes, o.min_stroke_length_m)
    if not strokes:
        raise UserError(
            f"all {n_before} strokes are shorter than {o.min_stroke_length_m:g} m: lower the minimum length"
        )
    if len(strokes) < n_before:
        notes.append(
            f"dropped {n_before - len(strokes)} strokes shorter than {o.min_stroke_length_m:g} m"
        )
    strokes = ordering.order_strokes(strokes, o.start_m, o.order, o.order_max_passes)
    strokes = [np.ascontiguousarray(s, dtype=np.float64) for s in strokes]
    return Drawing(strokes=tuple(strokes), board_size_m=tuple(o.board_size_m)), notes  # type: ignore[arg-type]


def load_drawing(spec: str, cfg: Config, **options: object) -> Drawing:
    """Any input to ordered strokes on the board (metres, board frame: centre origin, y up).

    ``spec``: an SVG, PNG/JPEG or x,y CSV path, ``text:...``, ``shape:NAME[:k=v,...]`` or a
    strokes.svg written by :func:`write_strokes_svg` (returned as stored: no refit, no reorder).
    ``options`` override the configuration per call, by the names of :class:`DrawOptions`
    (e.g. ``board_size_m=(0.5, 0.4)``, ``fit="none"``, ``start_m=(-0.18, -0.13)``,
    ``order="greedy"``). Raises UserError for bad input.
    """
    return load_drawing_notes(spec, cfg, **options)[0]
