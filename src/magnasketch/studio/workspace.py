"""The studio's work folder: every file the page can make the server read or write lives here.

Layout: ``uploads/<sha256[:16]>.<ext>`` (uploaded drawings, named by their bytes) and
``drawings/<id>/`` (one ``draw`` output folder per input and settings: the files ``draw`` writes,
plus ``settings.toml``, ``preview/`` (the strokes and plan stages of the preview) and
``flights/NNN/`` for the flights flown from it). The page only ever
names things by these ids and by a fixed list of file names; nothing it sends becomes a path.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_bytes

MAX_UPLOAD_BYTES = 5 * 1024 * 1024
"""Largest upload accepted (bytes): a line-art SVG or photo is far smaller."""
UPLOAD_EXT = (".svg", ".png", ".jpg", ".jpeg", ".csv")
"""Upload types, the ones ``draw`` reads (its loader then checks the content)."""
DRAWING_FILES = ("strokes.svg", "preview.png", "reference.csv", "trajectory.csv", "setpoints.csv",
                 "log.csv", "ink.png", "metrics.json", "report.html", "replay.html",
                 "settings.toml")  # fmt: skip
"""The files of a drawing folder the page may fetch."""
FLIGHT_FILES = ("log.csv", "flight.json", "metrics.json", "ink.png", "checks.txt", "output.txt")
"""The files of a flight folder the page may fetch."""
_UPLOAD_RE = re.compile(r"[0-9a-f]{16}\.(svg|png|jpg|jpeg|csv)")
_ID_RE = re.compile(r"[0-9a-f]{16}")


@dataclass(frozen=True)
class Workspace:
    """The work folder ``root`` (created on first use)."""

    root: Path

    def __post_init__(self) -> None:
        for sub in ("uploads", "drawings"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    def save_upload(self, filename: str, data: bytes) -> str:
        """Store an uploaded file's bytes; returns its upload id (``<hash>.<ext>``). Refuses an
        empty or too large file and a type ``draw`` does not read (UserError, one line)."""
        ext = Path(filename or "").suffix.lower()
        if ext not in UPLOAD_EXT:
            raise UserError(
                f"{_shown(filename)}: unknown file type {ext or '(no extension)'}: "
                "drop an SVG, PNG, JPEG or a CSV of x,y points"
            )
        if not data:
            raise UserError(f"{_shown(filename)} is empty")
        if len(data) > MAX_UPLOAD_BYTES:
            raise UserError(
                f"{_shown(filename)} is {len(data) / 1e6:.1f} MB, more than the "
                f"{MAX_UPLOAD_BYTES / 1e6:.0f} MB the studio accepts: simplify or shrink it"
            )
        name = hashlib.sha256(data).hexdigest()[:16] + (".jpg" if ext == ".jpeg" else ext)
        path = self.root / "uploads" / name
        if not path.is_file():
            atomic_write_bytes(path, data)
        return name

    def upload_path(self, upload_id: str) -> Path:
        """The stored file of ``upload_id`` (UserError if the id is malformed or unknown)."""
        if not isinstance(upload_id, str) or not _UPLOAD_RE.fullmatch(upload_id):
            raise UserError("unknown upload: drop the file again")
        path = self.root / "uploads" / upload_id
        if not path.is_file():
            raise UserError("unknown upload: drop the file again")
        return path

    def drawing_dir(self, drawing_id: str, create: bool = False) -> Path:
        """The folder of drawing ``drawing_id`` (UserError if malformed or, unless ``create``,
        not made yet)."""
        if not isinstance(drawing_id, str) or not _ID_RE.fullmatch(drawing_id):
            raise UserError("unknown drawing: preview it first")
        path = self.root / "drawings" / drawing_id
        if create:
            path.mkdir(parents=True, exist_ok=True)
        elif not path.is_dir():
            raise UserError("unknown drawing: preview it first")
        return path

    def drawing_file(self, drawing_id: str, name: str) -> Path:
        """A file of a drawing folder, by a name of :data:`DRAWING_FILES` (UserError otherwise)."""
        if name not in DRAWING_FILES:
            raise UserError(f"no such file {_shown(name)}")
        path = self.drawing_dir(drawing_id) / name
        if not path.is_file() and name == "preview.png":  # not rehearsed yet: the preview's
            path = path.parent / "preview" / name
        if not path.is_file():
            raise UserError(f"{name} is not there yet")
        return path

    def new_flight_dir(self, drawing_id: str) -> tuple[int, Path]:
        """A new numbered flight folder under the drawing: (number, path)."""
        base = self.drawing_dir(drawing_id) / "flights"
        base.mkdir(exist_ok=True)
        n = 1 + max((int(p.name) for p in base.iterdir() if p.name.isdigit()), default=0)
        path = base / f"{n:03d}"
        path.mkdir()
        return n, path

    def flight_file(self, drawing_id: str, number: int, name: str) -> Path:
        """A file of flight ``number`` of a drawing, by a name of :data:`FLIGHT_FILES`."""
        if name not in FLIGHT_FILES or not isinstance(number, int) or not 0 < number < 1000:
            raise UserError(f"no such file {_shown(name)}")
        path = self.drawing_dir(drawing_id) / "flights" / f"{number:03d}" / name
        if not path.is_file():
            raise UserError(f"{name} is not there yet")
        return path


def drawing_id(*parts: object) -> str:
    """A drawing folder id from what makes the drawing (input, options, settings)."""
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:16]


def _shown(name: str) -> str:
    """A user-given name, shortened and printable, for a message."""
    s = "".join(c if c.isprintable() else "?" for c in str(name))[:60]
    return repr(s)
