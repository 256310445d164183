"""Errors that the command line turns into exit status 2 and one clear line."""

from __future__ import annotations


class SysNavInputError(ValueError):
    """Bad input from a user: a file, a format version, an option or a goal.

    The message is the one line the user sees, so it must name the file or option and the problem.
    """


class FormatError(SysNavInputError):
    """A JSON document that cannot be used: not JSON, wrong version, missing or bad field."""

    def __init__(self, source: str, path: str, problem: str) -> None:
        self.source = source
        self.path = path
        self.problem = problem
        where = f"{source}: {path}" if path else source
        super().__init__(f"{where}: {problem}")
