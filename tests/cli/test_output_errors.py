"""Output paths that cannot be written: one line on stderr, exit code 2, nothing half-written.

Covers every command that writes: a path under a file, an output folder that is a file, a folder
without write permission (checked before any work, and as raised while writing) and a full disk
(raised while writing). Run in-process through :func:`magnasketch.cli.main`.
"""

from __future__ import annotations

import errno
import os
import sys
from pathlib import Path

import pytest

from magnasketch.cli import main


def run(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["magnasketch", *args])
    try:
        main()
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str) -> None:
    """Exit code 2 and stderr ending in exactly one ``error:`` line (notes may come before)."""
    assert code == 2, err
    lines = err.splitlines()
    assert "Traceback" not in err and lines and lines[-1].startswith("error: "), err
    assert sum(line.startswith("error") for line in lines) == 1, err


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


@pytest.fixture()
def ref_csv(tmp_path: Path) -> Path:
    """A tiny reference CSV and a trajectory-like input for the commands that read one."""
    from magnasketch.config import load_config
    from magnasketch.drawing import load_drawing
    from magnasketch.planning import plan
    from magnasketch.reference import write_reference

    cfg = load_config()
    ref = plan(load_drawing("shape:circle:r=0.02", cfg), cfg).reference
    p = tmp_path / "in" / "ref.csv"
    write_reference(ref, p)
    return p


def commands(blocked: str, ref: Path) -> dict[str, list[str]]:
    """Each writing command with its output (file or folder) at ``blocked``."""
    return {
        "strokes": ["strokes", "shape:circle", "-o", f"{blocked}/s.svg"],
        "strokes-preview": [
            "strokes",
            "shape:circle",
            "-o",
            "unused.svg",
            "--preview",
            f"{blocked}/p.png",
        ],
        "plan": ["plan", "shape:circle", "-o", f"{blocked}/r.csv"],
        "plan-plot": ["plan", "shape:circle", "-o", "unused.csv", "--plot", f"{blocked}/p.png"],
        "optimize": ["optimize", str(ref), "-o", f"{blocked}/t.csv"],
        "simulate": ["simulate", "--hl-baseline", str(ref), "-o", blocked],
        "draw": ["draw", "shape:circle", "-o", blocked],
        "demo": ["demo", "-o", blocked],
        "compare": ["compare", "shape:circle", "-o", blocked],
        "report": ["report", "-o", blocked],
        "replay": ["replay", "log.csv", "-o", f"{blocked}/r.html"],
        "analyze-csv": ["analyze", "--csv", f"{blocked}/a.csv"],
        "analyze-report": ["analyze", "--report", blocked],
        "fly": ["fly", "t.csv", "-o", blocked],
        "calibrate-board": ["calibrate-board", "--uri", "sim://", "-o", f"{blocked}/b.toml"],
    }


NAMES = list(commands("x", Path("r")))


@pytest.mark.parametrize("name", NAMES)
def test_output_under_a_file(tmp_path, monkeypatch, capsys, ref_csv, name) -> None:
    """A file where the output folder should be: refused before any work."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("keep me")
    before = _files(tmp_path)
    # folder outputs: the folder is a file; file outputs: a file stands where a parent should be
    args = [a.replace("afile/", "afile/sub/") for a in commands("afile", ref_csv)[name]]
    code, _, err = run(monkeypatch, capsys, *args)
    one_line_error(code, err)
    assert "afile" in err and "file" in err
    assert _files(tmp_path) == before and (tmp_path / "afile").read_text() == "keep me"


@pytest.mark.parametrize("name", NAMES)
def test_unwritable_folder(tmp_path, monkeypatch, capsys, ref_csv, name) -> None:
    """A folder the user may not write in (os.access says no: tests may run as root)."""
    monkeypatch.chdir(tmp_path)
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, m, **k: False if Path(p).resolve() == locked else real(p, m, **k)
    )
    args = commands("locked", ref_csv)[name]
    if args[-1] == "locked":
        args[-1] = "locked/run"
    code, _, err = run(monkeypatch, capsys, *args)
    one_line_error(code, err)
    assert "permission denied" in err
    assert not any(locked.iterdir())


def _fail_writes(monkeypatch, err_no: int) -> None:
    """Make writes fail as the operating system would: a full disk while the temporary file is
    written, a refused permission when it is created."""
    import tempfile

    def refuse(*a, dir=None, **k):  # noqa: ANN002, ANN003, ANN202, A002
        raise OSError(err_no, os.strerror(err_no), str(dir))

    def full(real, partial):  # noqa: ANN001, ANN202
        def write(self, *a, **k):  # noqa: ANN001, ANN002, ANN003, ANN202
            if self.name.endswith(".tmp"):
                real(self, partial)
                raise OSError(err_no, os.strerror(err_no), str(self))
            return real(self, *a, **k)

        return write

    if err_no == errno.ENOSPC:
        monkeypatch.setattr(Path, "write_text", full(Path.write_text, "partial"))
        monkeypatch.setattr(Path, "write_bytes", full(Path.write_bytes, b"partial"))
    else:
        monkeypatch.setattr(tempfile, "mkstemp", refuse)


@pytest.mark.parametrize("err_no", [errno.ENOSPC, errno.EACCES])
@pytest.mark.parametrize("name", ["strokes", "plan", "optimize"])
def test_failure_while_writing(tmp_path, monkeypatch, capsys, ref_csv, name, err_no) -> None:
    """A full disk (or a permission refused only at write time): one line, the old output kept."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    target = {"strokes": "s.svg", "plan": "r.csv", "optimize": "t.csv"}[name]
    (out / target).write_text("previous run")
    _fail_writes(monkeypatch, err_no)
    code, _, err = run(monkeypatch, capsys, *commands("o", ref_csv)[name])
    one_line_error(code, err)
    assert ("disk is full" in err) == (err_no == errno.ENOSPC)
    assert ("permission denied" in err) == (err_no == errno.EACCES)
    if err_no == errno.ENOSPC:  # names the output, not its temporary file
        assert f"{target}:" in err and ".tmp" not in err
    assert (out / target).read_text() == "previous run"
    assert _files(out) == {target}  # no temporary file left behind


def test_draw_disk_full_leaves_no_partial_file(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    _fail_writes(monkeypatch, errno.ENOSPC)
    code, _, err = run(monkeypatch, capsys, "draw", "shape:circle", "-o", "run")
    one_line_error(code, err)
    assert "disk is full" in err and "half-written" in err
    assert not list((tmp_path / "run").iterdir())


def test_output_that_is_a_folder(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    for args in (["strokes", "shape:circle", "-o", "d"], ["plan", "shape:circle", "-o", "d"]):
        code, _, err = run(monkeypatch, capsys, *args)
        one_line_error(code, err)
        assert "is a folder" in err and "d/" in err
