"""Output paths checked before any work, and operating-system errors as one line.

Every command that writes calls :func:`output_file` or :func:`output_folder` on its targets before
it computes anything, so a path that is a file, a folder that cannot be written or a missing
parent is refused in one line (exit code 2) and nothing is written. What can only happen while
writing (a full disk) reaches :func:`os_error_line` through :func:`magnasketch.cli.main`; the
writers themselves write to a temporary file and rename it, so no output is left half-written.
"""

from __future__ import annotations

import errno
import os
import re
from pathlib import Path

from magnasketch.errors import UserError


def _existing_ancestor(path: Path) -> Path:
    """The nearest ancestor of ``path`` that exists (``path`` itself excluded)."""
    p = path.absolute().parent
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_ancestor(path: Path, option: str) -> None:
    anc = _existing_ancestor(path)
    if not anc.is_dir():
        raise UserError(
            f"{option} {path}: {anc} is a file, not a folder; choose a path inside a folder"
        )
    if not os.access(anc, os.W_OK | os.X_OK):
        raise UserError(
            f"{option} {path}: cannot write in {anc} (permission denied); choose a folder you can "
            "write to"
        )


def output_file(path: Path | None, option: str = "--output", example: str = "out") -> None:
    """Refuse, in one line, an output file path that cannot be written: a folder, a path under a
    file, a folder without write permission. ``None`` (an output not asked for) passes;
    ``example`` is the file name suggested for a folder."""
    if path is None:
        return
    if path.is_dir():
        raise UserError(f"{option} {path} is a folder: give a file name, e.g. {path / example}")
    if path.exists() and not os.access(path, os.W_OK):
        raise UserError(f"{option} {path} is read-only: choose another file or make it writable")
    _check_ancestor(path, option)


def output_folder(path: Path | None, option: str = "--output") -> None:
    """Refuse, in one line, an output folder that cannot be used: an existing file, a path under
    a file, a folder (or parent) without write permission. ``None`` passes."""
    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise UserError(
            f"{option} {path} is a file, not a folder: give a folder name (e.g. {path}-out) or "
            "remove the file"
        )
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise UserError(
                f"{option} {path}: cannot write in it (permission denied); choose a folder you "
                "can write to"
            )
        return
    _check_ancestor(path, option)


_HINTS = {
    errno.ENOSPC: "the disk is full: free some space or choose another output folder",
    errno.EDQUOT: "the disk quota is exceeded: free some space or choose another output folder",
    errno.EACCES: "permission denied: choose a path you can write to",
    errno.EPERM: "operation not permitted: choose a path you can write to",
    errno.EROFS: "the file system is read-only: choose another output path",
    errno.EEXIST: "a file is in the way: choose another output path or remove that file",
    errno.ENOTDIR: "a file stands where a folder is needed: choose another output path",
    errno.EISDIR: "that is a folder: give a file name",
    errno.ENOENT: "no such file or folder: check the path",
    errno.ENAMETOOLONG: "the name is too long: choose a shorter path",
}


_TEMP = re.compile(r"^\.(?P<name>.+)\.[^.]+\.tmp$")  # fileio.atomic_path's temporary name


def os_error_line(e: OSError) -> str:
    """One line for an operating-system error: which file, what went wrong, what to do; says
    that outputs already written are complete (every writer renames a finished temporary file).
    A temporary file of :func:`magnasketch.fileio.atomic_path` is named by its target."""
    where = str(e.filename) if e.filename is not None else ""
    tmp = _TEMP.match(Path(where).name) if where else None
    if tmp:
        where = str(Path(where).with_name(tmp["name"]))
    if getattr(e, "filename2", None):
        where = f"{where} -> {e.filename2}"
    hint = _HINTS.get(e.errno or -1)
    what = hint or f"{e.strerror or type(e).__name__}: check the path and the device"
    line = f"{where}: {what}" if where else what
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        line += " (files already written are complete; none is half-written)"
    return " ".join(line.split())
