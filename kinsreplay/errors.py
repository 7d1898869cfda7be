"""User-facing errors.

Anything a user can cause (a bad file, a bad option, a channel a mode needs but the recording
lacks) is raised as :class:`KinsError` with a one-line message naming the file, line or
message and what is wrong.  The CLI prints that line on stderr and exits with ``exit_code``;
``--debug`` shows the traceback too.  Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class KinsError(Exception):
    """An error caused by the input or the options, reported as one line."""

    exit_code: int = 2

    def __init__(self, message: str, *, exit_code: int | None = None) -> None:
        super().__init__(message)
        if exit_code is not None:
            self.exit_code = exit_code


class InputError(KinsError):
    """A file that cannot be read as what it should be (missing, truncated, malformed)."""


class ConfigError(KinsError):
    """A configuration file or option that is invalid (unknown key, wrong type, bad value)."""
