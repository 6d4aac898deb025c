"""OpenGL platform selection: must run before anything imports OpenGL (docs/design.md)."""

from __future__ import annotations

import os
import sys
import types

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


class _NoViewer:
    """pyrender's ``Viewer`` where its module was left out (``leave_out_pyrender_viewer``)."""

    def __init__(self, *args, **kwargs):
        raise RuntimeError("pyrender's interactive Viewer is left out by "
                           "sim/render/platform.py (offscreen rendering only); import "
                           "pyrender before sim.render to use it")


def leave_out_pyrender_viewer() -> None:
    """Keep pyrender from importing its interactive viewer (pyglet and its window system),
    which offscreen rendering never uses and which costs about 0.1 s of CPU in every process
    that imports pyrender (every generator worker): unless pyrender is imported already, its
    ``pyrender.viewer`` module is a stub whose ``Viewer`` says so when used."""
    if "pyrender" in sys.modules or "pyrender.viewer" in sys.modules:
        return
    stub = types.ModuleType("pyrender.viewer",
                            "pyrender's viewer, left out (sim/render/platform.py)")
    stub.Viewer = _NoViewer
    sys.modules["pyrender.viewer"] = stub
