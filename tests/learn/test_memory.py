"""The allocator policy (learn/memory.py), in fresh processes: a large freed block is kept for
reuse (no new page faults when it is allocated again), and a bad setting is named."""

import subprocess
import sys

import pytest

from learn.memory import keep_freed_memory
from sim.core.errors import ConfigError
from tests.helpers import ROOT

FAULTS = """
import resource, sys
import numpy as np
from learn.memory import keep_freed_memory
took = keep_freed_memory()
for _ in range(3):
    a = np.ones(64 << 20, np.uint8); del a  # 64 MB, above glibc's mmap threshold
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(5):
    a = np.ones(64 << 20, np.uint8); del a
print(took, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def faults(setting: str) -> tuple[str, int]:
    run = subprocess.run([sys.executable, "-c", FAULTS], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env={"ROTSIM_KEEP_FREED_MEMORY": setting,
                                                      "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stderr
    took, n = run.stdout.split()
    return took, int(n)


def test_freed_memory_is_reused_without_page_faults():
    took, kept = faults("1")
    off, default = faults("0")
    assert (took, off) == ("True", "False")
    # glibc's default: fresh pages every time, at least one fault per 2 MB even where numpy
    # asks for transparent huge pages
    assert default >= 0.9 * 5 * (64 << 20) // (2 << 20)
    assert kept <= default / 20


def test_a_bad_setting_is_named(monkeypatch):
    monkeypatch.setenv("ROTSIM_KEEP_FREED_MEMORY", "yes")
    with pytest.raises(ConfigError, match="ROTSIM_KEEP_FREED_MEMORY: expected 0 or 1, got 'yes'"):
        keep_freed_memory()
