"""The page's choices (input and drawing options) as what the CLI takes: an input spec, the
drawing flags of ``strokes``/``draw`` and a settings TOML for ``--config``.

A drawing folder's ``settings.toml`` is the studio's ``--config`` file (if any) plus the options
``draw`` has no flag for (the drawing speed); the configuration is then built by the CLI's own
functions (:func:`magnasketch.config.load_config`, :func:`~magnasketch.cli.drawing_opts.
with_drawing_options`), so ``magnasketch draw SPEC FLAGS -c settings.toml`` makes the same files.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from magnasketch.config import Config, load_config
from magnasketch.errors import UserError
from magnasketch.studio.workspace import Workspace, drawing_id

MAX_TEXT = 120
"""Longest text input (characters)."""
SHAPES = ("figure8", "circle", "spiral", "star", "lissajous", "rect")
_SHAPE_RE = re.compile(r"[a-z0-9]+(:[a-z_]+=[-+0-9.eE]+(,[a-z_]+=[-+0-9.eE]+)*)?")
FITS = ("auto", "contain", "shrink", "none")


@dataclass(frozen=True)
class Choice:
    """A drawing as the CLI takes it: ``spec`` (draw's INPUT), ``flags`` (draw's drawing
    options, ``--fit`` ...), ``settings`` (the text of its ``--config`` TOML), ``preset``."""

    spec: str
    flags: dict[str, str]
    settings: str
    preset: str | None

    @property
    def id(self) -> str:
        """The drawing folder's id."""
        return drawing_id(self.spec, sorted(self.flags.items()), self.settings, self.preset)

    def cli_args(self, settings_path: Path, out: Path) -> list[str]:
        """``magnasketch`` arguments that draw this into ``out`` (on the simulator)."""
        args = ["draw", self.spec]
        for k, v in self.flags.items():
            args += [f"--{k}", v]
        if self.preset:
            args += ["--preset", self.preset]
        return [*args, "-c", str(settings_path), "-o", str(out)]

    def config(self, settings_path: Path) -> Config:
        """The configuration ``draw`` builds from these arguments."""
        from magnasketch.cli import drawing_opts as dopt

        over = dopt.drawing_overrides(
            fit=self.flags.get("fit"),
            rotate=float(self.flags["rotate"]) if "rotate" in self.flags else None,
            font=self.flags.get("font"),
        )
        return dopt.with_drawing_options(load_config(self.preset, settings_path), over)


def examples() -> list[str]:
    """The bundled example names (``example:NAME``)."""
    from magnasketch.drawing.load import EXAMPLES

    return sorted(p.stem for p in EXAMPLES.glob("*") if p.suffix.lower() in (".svg", ".csv", ".png"))


def choice_from_request(
    body: Any, ws: Workspace, base_config: Path | None, preset: str | None,
    board: Path | None = None,
) -> Choice:
    """Check the page's JSON ``{"source": {"kind", "value"}, "options": {...}}`` and turn it into
    a :class:`Choice` (settings: ``base_config``, then the ``board`` calibration TOML if given,
    then the options); UserError with one line saying what is wrong."""
    if not isinstance(body, dict) or not isinstance(body.get("source"), dict):
        raise UserError("choose an input: a file, a text, a shape or an example")
    src, opts = body["source"], body.get("options") or {}
    kind, value = src.get("kind"), src.get("value")
    if not isinstance(value, str) or not value.strip():
        raise UserError("choose an input: a file, a text, a shape or an example")
    if not isinstance(opts, dict):
        raise UserError("the drawing options must be a set of name: value")
    value = value.strip()
    if kind == "upload":
        spec = str(ws.upload_path(value))
    elif kind == "text":
        if len(value) > MAX_TEXT or not value.isprintable():
            raise UserError(f"the text must be one line of at most {MAX_TEXT} characters")
        spec = "text:" + value
    elif kind == "shape":
        if not _SHAPE_RE.fullmatch(value) or value.split(":")[0] not in SHAPES:
            raise UserError(f"unknown shape {value[:40]!r}: choose one of {', '.join(SHAPES)}")
        spec = "shape:" + value
    elif kind == "example":
        if value not in examples():
            raise UserError(f"unknown example {value[:40]!r}: choose one of {', '.join(examples())}")
        spec = "example:" + value
    else:
        raise UserError("choose an input: a file, a text, a shape or an example")
    flags: dict[str, str] = {}
    fit = opts.get("fit") or None
    if fit is not None:
        if fit not in FITS:
            raise UserError(f"fit {str(fit)[:20]!r}: choose one of {', '.join(FITS)}")
        flags["fit"] = fit
    rotate = _number(opts.get("rotate"), "rotate (deg)", -360.0, 360.0)
    if rotate:
        flags["rotate"] = f"{rotate:g}"
    font = opts.get("font") or None
    if font is not None:
        if not isinstance(font, str) or not re.fullmatch(r"[a-z0-9_]{1,30}", font):
            raise UserError("font: give a Hershey font name, e.g. futural")
        flags["font"] = font
    extra: dict[str, dict[str, Any]] = {}
    speed = _number(opts.get("speed"), "speed (m/s)", 0.01, 2.0)
    if speed is not None:
        extra["planning"] = {"speed_mps": speed}
    return Choice(spec, flags, settings_toml(base_config, extra, board), preset)


def _number(v: Any, what: str, lo: float, hi: float) -> float | None:
    if v is None or v == "":
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise UserError(f"{what}: give a number") from None
    if not math.isfinite(x) or not lo <= x <= hi:
        raise UserError(f"{what}: give a number from {lo:g} to {hi:g}")
    return x


def settings_toml(
    base: Path | None, extra: dict[str, dict[str, Any]], board: Path | None = None
) -> str:
    """The TOML text of ``base`` (a --config file, or nothing), with the sections of ``board`` (a
    calibrate-board TOML) and then ``extra`` on top."""
    data: dict[str, Any] = {}
    for layer in (base, board):
        if layer is None:
            continue
        try:
            more = tomllib.loads(layer.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise UserError(f"config file {layer}: {e}") from None
        for k, v in more.items():
            if isinstance(v, dict) and isinstance(data.get(k), dict):
                data[k].update(v)
            else:
                data[k] = v
    for sec, table in extra.items():
        data.setdefault(sec, {}).update(table)
    top = [f"{k} = {_toml(v)}" for k, v in data.items() if not isinstance(v, dict)]
    out = ["# written by magnasketch studio: the settings of this drawing (draw -c settings.toml)",
           *top]  # fmt: skip
    for sec, table in data.items():
        if isinstance(table, dict):
            out += ["", f"[{sec}]", *(f"{k} = {_toml(v)}" for k, v in table.items())]
    return "\n".join(out) + "\n"


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    raise UserError(f"config value {v!r} cannot be written back as TOML")


def option_help() -> list[dict[str, str]]:
    """The drawing options the page offers: name, default and meaning (from the config's own
    field documentation)."""
    from magnasketch.config import iter_fields

    cfg = load_config()
    docs = {(s, n): (v, u, d) for s, n, v, u, d in iter_fields(cfg)}
    rows = []
    for name, key in (("fit", ("drawing", "fit")), ("rotate", ("drawing", "rotate_deg")),
                      ("font", ("drawing", "text_font")), ("speed", ("planning", "speed_mps"))):  # fmt: skip
        v, u, d = docs[key]
        rows.append({"name": name, "default": f"{v}{' ' + u if u else ''}", "meaning": d,
                     "key": ".".join(key)})  # fmt: skip
    return rows
