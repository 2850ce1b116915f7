"""Command line: thin wrappers that parse arguments, call one library function and print.

Every command raises :class:`magnasketch.errors.UserError` for bad input; :func:`main` turns it into
a one-line ``error: ...`` on stderr and exit code 2, without a traceback; so does an operating-system
error (an output path that is a file, a folder that cannot be written, a full disk).
"""

from __future__ import annotations

import importlib
import sys

from magnasketch.cli.app import app
from magnasketch.errors import UserError

__all__ = ["app", "main"]

# each module registers its commands on ``app``; this order is the order --help lists them
for _module in ("draw", "drawing", "planning", "core", "sim", "flight", "identify", "refine",
                "results", "score", "studio"):
    importlib.import_module(f"magnasketch.cli.{_module}_cmds")


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except UserError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        sys.exit(2)
    except OSError as e:  # a path that cannot be written, a full disk: one line, not a traceback
        from magnasketch.cli.outputs import os_error_line

        print(f"error: {os_error_line(e)}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
