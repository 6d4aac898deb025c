"""What a backend's worker runs for one shard, and how its failure travels back as plain text."""

from __future__ import annotations

import traceback
from collections.abc import Callable
from pathlib import Path

from sim.generate.config import GenerateConfig


class ShardFailure(Exception):
    """A worker's failure on one shard, as plain text: picklable whatever the original error
    held (an OpenGL error carries ctypes pointers, which cannot cross a process boundary)."""

    def __init__(self, shard: int, message: str, errno: int | None = None):
        super().__init__(shard, message, errno)
        self.shard, self.message = shard, message
        self.errno = errno  # the original error's, for an OSError (e.g. ENOSPC: disk full)

    def __str__(self) -> str:
        return f"shard {self.shard}: {self.message}"


MESSAGE_CHARS = 400  # a worker's error message is cut to this many characters


def run_shard(config: GenerateConfig, k: int,
              progress: Callable[[int], None] | None = None) -> dict:
    """``generate_shard(config, k)`` as a backend's worker runs it: any error comes back as a
    ShardFailure naming the shard, the error's type, its message on one line and where it was
    raised."""
    from sim.generate.shard import generate_shard  # late: the test replaces it

    try:
        return generate_shard(config, k, progress)
    except Exception as exc:
        raise ShardFailure(k, describe_error(exc),
                           exc.errno if isinstance(exc, OSError) else None) from None


def describe_error(exc: BaseException) -> str:
    """One line: "Type: message (at file:line in function)", the message's whitespace
    collapsed and cut to MESSAGE_CHARS."""
    message = " ".join(str(exc).split())
    if len(message) > MESSAGE_CHARS:
        message = message[:MESSAGE_CHARS] + "..."
    where = traceback.extract_tb(exc.__traceback__)
    at = f" (at {Path(where[-1].filename).name}:{where[-1].lineno} in {where[-1].name})" \
        if where else ""
    return f"{type(exc).__name__}: {message}{at}"
