"""The render, occlusion and occlusion-control tests again under EGL.

The OpenGL platform is fixed when ``sim.render`` is first imported, so the EGL run is a pytest
subprocess with ``PYOPENGL_PLATFORM=egl``. Mesa's EGL runs on llvmpipe without a GPU
(scripts/setup.sh installs libegl1, libegl-mesa0 and libgbm1), which exercises the GPU code
path: pyrender's own framebuffer, no framebuffer 0. The occlusion-control tests that take
minutes (distributions, sweeps) run under OSMesa only; the ones kept here run generate's
controller in spawned workers under EGL.
"""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
from xml.etree import ElementTree

import pytest

from tests.helpers import ROOT

EGL_TESTS = ["tests/sim/render/test_renderer.py", "tests/sim/annotate/test_occlusion.py",
             "tests/sim/control/test_controller.py", "tests/sim/render/test_pyrender_adapter.py",
             "tests/sim/render/test_renderer_combined_pass.py"]
#: the reduced twin of the default run: the renderer itself (passes, projection, memory) and
#: the adapter's contract with pyrender's internals, where EGL's own framebuffer matters
EGL_TESTS_REDUCED = ["tests/sim/render/test_renderer.py",
                     "tests/sim/render/test_pyrender_adapter.py",
                     "tests/sim/render/test_renderer_combined_pass.py"]
SKIP_UNDER_EGL = "uniform or sweep"  # minutes each; their code paths are covered above


def collected(env: dict, tests: list[str]) -> set[tuple[str, str]]:
    """(junit classname, name) of every test pytest selects from ``tests`` (collection
    only): ``tests/<a>/test_b.py::C::test_d[x]`` is ("tests.a.test_b.C", "test_d[x]")."""
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "--collect-only",
                          "-p", "no:cacheprovider", "-k", f"not ({SKIP_UNDER_EGL})",
                          *tests], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    ids = [line.strip().split("::") for line in run.stdout.splitlines() if "::" in line]
    return {(".".join([parts[0].removesuffix(".py").replace("/", "."), *parts[1:-1]]),
             parts[-1]) for parts in ids}


@pytest.mark.skipif(os.environ.get("PYOPENGL_PLATFORM") == "egl",
                    reason="this is the EGL run already")
@pytest.mark.parametrize("tests, at_least", [
    pytest.param(EGL_TESTS, 25, marks=pytest.mark.slow, id="render-occlusion-control"),
    pytest.param(EGL_TESTS_REDUCED, 15, id="render"),
])
def test_render_and_occlusion_tests_pass_under_egl(tmp_path, tests, at_least):
    """Every selected test passes under EGL: none fails, none is skipped, and the passed ids
    are exactly those collected (a renamed or deselected test is noticed). The default run
    takes the renderer's tests; the slow one adds occlusion and its control."""
    if ctypes.util.find_library("EGL") is None:
        pytest.fail("libEGL is missing: run scripts/setup.sh as root (it installs libegl1 "
                    "libegl-mesa0 libgbm1)")
    env = {**os.environ, "PYOPENGL_PLATFORM": "egl"}
    report = tmp_path / "egl.xml"
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-k", f"not ({SKIP_UNDER_EGL})", f"--junitxml={report}",
                          *tests], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=280)
    tail = run.stdout[-4000:] + run.stderr[-2000:]
    assert run.returncode == 0, f"under EGL:\n{tail}"
    passed, other = set(), []
    for case in ElementTree.parse(report).iter("testcase"):
        key = (case.get("classname"), case.get("name"))
        if {child.tag for child in case} & {"skipped", "failure", "error"}:
            other.append(key)
        else:
            passed.add(key)
    assert not other, f"not passed under EGL: {other}"
    expected = collected({k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"},
                         tests)
    assert len(expected) >= at_least and passed == expected, (sorted(expected ^ passed), tail)
