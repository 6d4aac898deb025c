"""OpenGL platform selection: must run before anything imports OpenGL (docs/design.md)."""

from __future__ import annotations

import os

BACKENDS = ("osmesa", "egl")


def select_platform(backend: str | None = None) -> str:
    """Set ``PYOPENGL_PLATFORM`` (osmesa by default) unless OpenGL is already imported.

    llvmpipe renders with one thread per core; a process that does not say otherwise is given
    one thread (``LP_NUM_THREADS=1``), the right setting for one worker process per core.
    """
    backend = backend or os.environ.get("PYOPENGL_PLATFORM", "osmesa")
    if backend not in BACKENDS:
        raise ValueError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    os.environ["PYOPENGL_PLATFORM"] = backend
    os.environ.setdefault("LP_NUM_THREADS", "1")
    return backend
