"""An error raised in a worker reaches the user as one line naming the shard."""

from __future__ import annotations

import ctypes
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

import sim.generate.shard
from sim.generate.config import build_config
from sim.generate.worker import ShardFailure, run_shard
from tests.helpers import ROOT


class PointerError(Exception):
    """Like PyOpenGL's GLError: an exception that holds ctypes pointers."""

    def __init__(self, message: str):
        super().__init__(message)
        self.arguments = (ctypes.pointer(ctypes.c_int(1)),)


def test_an_unpicklable_error_becomes_a_picklable_shard_error(monkeypatch, tmp_path):
    def fails(config, k, progress=None):
        raise PointerError("glReadPixels failed\n\tinvalid operation")

    with pytest.raises(ValueError, match="ctypes objects containing pointers"):
        pickle.dumps(PointerError("x"))
    monkeypatch.setattr(sim.generate.shard, "generate_shard", fails)
    config = build_config({}, {"objects": "drill", "frames": 4, "out": str(tmp_path / "d")})
    with pytest.raises(ShardFailure) as caught:
        run_shard(config, 3)
    again = pickle.loads(pickle.dumps(caught.value))
    assert again.shard == 3
    assert str(again) == (f"shard 3: PointerError: glReadPixels failed invalid operation "
                          f"(at {Path(__file__).name}:{fails.__code__.co_firstlineno + 1} "
                          "in fails)")


def test_a_failing_worker_is_one_line_naming_the_shard(tmp_path):
    """A real failure in spawned workers: an EGL device that does not exist."""
    env = {**os.environ, "PYOPENGL_PLATFORM": "egl", "EGL_DEVICE_ID": "99"}
    run = subprocess.run([sys.executable, "-m", "sim.cli.generate", "--objects", "drill",
                          "--frames", "4", "--frames-per-shard", "2", "--workers", "2",
                          "--out", str(tmp_path / "d")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert "Traceback" not in run.stderr
    error = [line for line in run.stderr.splitlines() if "error" in line]
    assert len(error) == 1
    assert error[0].startswith("sim-generate: error: shard ")
    assert "ValueError: Invalid device ID (99)" in error[0]
    assert "rerun the same command to resume" in error[0]
