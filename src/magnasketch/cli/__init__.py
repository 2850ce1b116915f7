"""Command line: thin wrappers that parse arguments, call one library function and print.

Every command raises :class:`magnasketch.errors.UserError` for bad input; :func:`main` turns it into
a one-line ``error: ...`` on stderr and exit code 2, without a traceback.
"""

from __future__ import annotations

import sys

from magnasketch.cli import (  # noqa: F401  (imported for their command registrations)
    core_cmds,
    draw_cmds,
    drawing_cmds,
    flight_cmds,
    planning_cmds,
    results_cmds,
    sim_cmds,
)
from magnasketch.cli.app import app
from magnasketch.errors import UserError

__all__ = ["app", "main"]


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
