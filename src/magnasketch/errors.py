"""Errors that reach the user as one line (exit code 2), never as a traceback."""


class UserError(Exception):
    """Bad input or an impossible request: the message says what is wrong and what to do."""


class SolverError(UserError):
    """A numerical solver could not certify its answer; nothing is written."""
