"""The render, occlusion and occlusion-control tests again under EGL.

The OpenGL platform is fixed when ``sim`` is first imported, so the EGL run is a pytest
subprocess with ``PYOPENGL_PLATFORM=egl``. Mesa's EGL runs on llvmpipe without a GPU
(scripts/setup.sh installs libegl1, libegl-mesa0 and libgbm1), which exercises the GPU code
path: pyrender's own framebuffer, no framebuffer 0. The occlusion-control tests that take
minutes (distributions, sweeps) run under OSMesa only; the ones kept here run generate's
controller in spawned workers under EGL.
"""

from __future__ import annotations

import ctypes.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EGL_TESTS = ["tests/test_render.py", "tests/test_occlusion.py",
             "tests/test_occlusion_control.py", "tests/test_pyrender_adapter.py"]
SKIP_UNDER_EGL = "uniform or sweep"  # minutes each; their code paths are covered above
EXPECTED_AT_LEAST = 25  # tests the subprocess must pass (28 when written)


@pytest.mark.skipif(os.environ.get("PYOPENGL_PLATFORM") == "egl",
                    reason="this is the EGL run already")
def test_render_and_occlusion_tests_pass_under_egl():
    if ctypes.util.find_library("EGL") is None:
        pytest.fail("libEGL is missing: run scripts/setup.sh as root (it installs libegl1 "
                    "libegl-mesa0 libgbm1)")
    env = {**os.environ, "PYOPENGL_PLATFORM": "egl"}
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-k", f"not ({SKIP_UNDER_EGL})", *EGL_TESTS],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=280)
    tail = run.stdout[-4000:] + run.stderr[-2000:]
    assert run.returncode == 0, f"under EGL:\n{tail}"
    passed = re.search(r"(\d+) passed", run.stdout)
    assert passed and int(passed.group(1)) >= EXPECTED_AT_LEAST, tail
