"""The GL platform (sim/render/platform.py), chosen in fresh processes: osmesa by default,
a bad name refused, one llvmpipe thread unless told otherwise, pyrender's viewer left out."""

import os
import subprocess
import sys

import pytest

from sim.render.platform import BACKENDS, select_platform
from tests.helpers import ROOT


def run(code: str, **env: str) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items()
             if k not in ("PYOPENGL_PLATFORM", "LP_NUM_THREADS")}
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env={**clean, **env},
                          capture_output=True, text=True, timeout=120)


def test_defaults_to_osmesa_with_one_llvmpipe_thread():
    done = run("import os, sim.render; print(os.environ['PYOPENGL_PLATFORM'], "
               "os.environ['LP_NUM_THREADS'])")
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["osmesa", "1"]
    kept = run("import os, sim.render; print(os.environ['LP_NUM_THREADS'])", LP_NUM_THREADS="4")
    assert kept.stdout.split() == ["4"]


def test_a_bad_platform_is_refused():
    assert BACKENDS == ("osmesa", "egl")
    with pytest.raises(ValueError, match="expected one of osmesa, egl, got 'glx'"):
        select_platform("glx")


def test_the_viewer_is_a_stub_that_says_so():
    done = run("import sim.render, pyrender\n"
               "try:\n    pyrender.Viewer(None)\nexcept RuntimeError as e:\n    print(e)")
    assert done.returncode == 0, done.stderr
    assert "left out by sim/render/platform.py" in done.stdout
