"""Library output kept off the user's terminal: what C libraries print (pybullet's banner,
V-HACD's usage text and progress) goes to a log file or nowhere, at the file-descriptor level,
so that it cannot slip past Python's ``sys.stdout``."""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

_LIBC = ctypes.CDLL(None)


@contextmanager
def output_to(log: str | Path) -> Iterator[None]:
    """Send this process's stdout and stderr (file descriptors 1 and 2) to ``log`` (appended;
    ``os.devnull`` to drop them) for the block. C's buffered output is flushed into the log
    before the descriptors are given back, and Python's before they are taken."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    try:
        with open(log, "ab") as sink:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            try:
                yield
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                _LIBC.fflush(None)
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
    finally:
        os.close(saved[0])
        os.close(saved[1])


def quiet_import(name: str) -> ModuleType:
    """``import name`` with whatever it prints on import dropped (pybullet's build banner)."""
    if name in sys.modules:
        return sys.modules[name]
    with output_to(os.devnull):
        return importlib.import_module(name)
