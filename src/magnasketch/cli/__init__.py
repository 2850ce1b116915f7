"""Command line: thin wrappers that parse arguments, call one library function and print.

Every command raises :class:`magnasketch.errors.UserError` for bad input; :func:`main` turns it into
a one-line ``error: ...`` on stderr and exit code 2, without a traceback.
"""

from __future__ import annotations

import importlib
import sys

from magnasketch.cli.app import app
from magnasketch.errors import UserError

__all__ = ["app", "main"]

# each module registers its commands on ``app``; this order is the order --help lists them
for _module in ("draw", "drawing", "planning", "core", "sim", "flight", "results"):
    importlib.import_module(f"magnasketch.cli.{_module}_cmds")


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
