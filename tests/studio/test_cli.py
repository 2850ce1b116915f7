"""`magnasketch studio`'s own bad input: one line, exit code 2, no traceback."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "magnasketch", "studio", *args],
                          capture_output=True, text=True, timeout=60)  # fmt: skip


def test_bad_port_busy_port_and_bad_config_are_one_line(tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        cases = [(["--port", "70000"], "0..65535"),
                 (["--port", str(port)], "try another --port"),
                 (["--config", str(tmp_path / "none.toml")], "not found")]  # fmt: skip
        for args, words in cases:
            r = run(*args, "--work", str(tmp_path / "w"))
            assert r.returncode == 2, r.stderr
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error:") and words in lines[0], r.stderr
            assert "Traceback" not in r.stderr
