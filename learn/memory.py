"""The training and evaluation processes' allocator policy: freed memory is kept for reuse.

glibc hands every block over its mmap threshold (32 MB at most) back to the kernel when it is
freed, so each step's large tensors (DG's (B N, C) activations are 33 MB and more at batch 128)
come back as fresh pages, faulted in one page at a time on first touch: about 290,000 faults a
DG training step on this machine (scripts/bench_memory.py; studies/03_network_speed/README.md).
``mallopt(M_MMAP_MAX, 0)`` serves them from the heap and a high ``M_TRIM_THRESHOLD`` keeps the
freed heap, which the following steps reuse (none in the last three of 12 steps). The price is
memory: the heap keeps its fragments, and a DG training step at batch 128 holds 1.8 GB instead
of 0.9 GB. Called by learn-train, eval-run and the benchmarks; ``ROTSIM_KEEP_FREED_MEMORY=0``
leaves glibc's default; glibc only, elsewhere nothing changes."""

from __future__ import annotations

import ctypes
import ctypes.util
import os

from sim.core.errors import ConfigError

M_TRIM_THRESHOLD = -1  # glibc's malloc.h
M_MMAP_MAX = -4
KEEP_BYTES = 2**31 - 1  # the largest threshold mallopt takes (an int)


def keep_freed_memory() -> bool:
    """Set the policy for this process (and the workers it forks). True where it took;
    ConfigError for a ROTSIM_KEEP_FREED_MEMORY other than 0 or 1."""
    match os.environ.get("ROTSIM_KEEP_FREED_MEMORY", "1"):
        case "0":
            return False
        case "1":
            pass
        case other:
            raise ConfigError(f"ROTSIM_KEEP_FREED_MEMORY: expected 0 or 1, got {other!r}")
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):  # not glibc (musl, macOS): nothing to set
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, KEEP_BYTES))
