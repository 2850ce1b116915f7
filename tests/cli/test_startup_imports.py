"""Start-up: the command line imports only what a command uses (docs/performance.md).

Behaviour, not timing: a fresh interpreter that imports the CLI (every command registered, as
``magnasketch --help`` does) must not have loaded the heavy libraries; the commands import them
when they run.
"""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("numba", "scipy", "matplotlib", "cflib", "cvxpy", "PIL", "skimage")


def _loaded_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"],
        capture_output=True, text=True, timeout=120, check=True,
    ).stdout  # fmt: skip
    return {m.split(".")[0] for m in json.loads(out.splitlines()[-1])}


def test_importing_the_cli_loads_no_heavy_library() -> None:
    assert _loaded_after("import magnasketch.cli").isdisjoint(HEAVY)


def test_help_loads_no_heavy_library() -> None:
    code = (
        "import sys\nfrom magnasketch.cli import app\nsys.argv = ['magnasketch', '--help']\n"
        "try:\n    app()\nexcept SystemExit:\n    pass"
    )
    assert _loaded_after(code).isdisjoint(HEAVY)
