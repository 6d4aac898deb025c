"""The errors every stage shares, and the one-line error a command prints for them."""

from __future__ import annotations

import sys


class ConfigError(ValueError):
    """A bad option or config file: the message names the flag or file and what was expected."""


class ExportError(ValueError):
    """A dataset or option an export cannot use, or a model missing for one of its objects:
    names the file or flag and what was expected."""


def fail(prog: str, exc: Exception) -> int:
    """Print ``PROG: error: MESSAGE`` on stderr (one line, no traceback); the exit code, 2."""
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return 2
