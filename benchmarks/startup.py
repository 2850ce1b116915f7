"""Fixed start-up of the command line, measured side by side:
``python benchmarks/startup.py [-n 7] [--src OTHER/src ...]``.

Each command runs ``n`` times, the commands (and the source trees: this checkout's and each
``--src``, e.g. an older commit's ``git archive``) interleaved round by round, so that a busy moment
of a shared machine hits all of them alike; prints best-of and median wall-clock seconds and each
command's best against a bare ``python -c pass``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "import magnasketch.cli": ["-c", "import magnasketch.cli"],
    "magnasketch --help": ["-m", "magnasketch", "--help"],
    "magnasketch --version": ["-m", "magnasketch", "--version"],
    "magnasketch config show": ["-m", "magnasketch", "config", "show"],
    "magnasketch strokes shape:circle": ["-m", "magnasketch", "strokes", "shape:circle", "-o", "{tmp}/s.svg"],
}  # fmt: skip


def main() -> None:
    """Run the rounds and print the table (s)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("-n", type=int, default=7, help="rounds")
    ap.add_argument("--src", action="append", default=[], help="another source tree to compare")
    a = ap.parse_args()
    trees = [str(Path(__file__).resolve().parents[1] / "src"), *a.src]
    times: dict[tuple[str, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.n):
            for name, args in COMMANDS.items():
                for tree in trees:
                    cmd = [sys.executable, *(x.format(tmp=tmp) for x in args)]
                    env = {**os.environ, "PYTHONPATH": tree}
                    t0 = time.perf_counter()
                    subprocess.run(cmd, check=True, capture_output=True, cwd=Path(tmp), env=env)
                    times.setdefault((name, tree), []).append(time.perf_counter() - t0)
    for tree in trees:
        base = min(times[("python -c pass", tree)])
        print(f"{tree}\n{'command':34s} {'best s':>7s} {'median s':>9s} {'best - python':>14s}")
        for name in COMMANDS:
            ts = times[(name, tree)]
            print(f"{name:34s} {min(ts):7.3f} {statistics.median(ts):9.3f} {min(ts) - base:14.3f}")


if __name__ == "__main__":
    main()
