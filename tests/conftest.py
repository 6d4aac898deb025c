"""Shared fixtures: the real YCB sample meshes, the tiny generation jobs.

The datasets and the tiny trained models are made once per test run, not once per xdist
worker: ``made_once`` builds each under a file lock in the run's common temporary folder, and
the other workers wait for it and read the same files (the fixtures are read-only).

Under pytest-xdist (``scripts/test.sh`` runs two workers per core) each worker computes on one
thread: torch's OpenMP threads of two workers on two cores wait on each other, which made the
training tests four times slower than run alone. Set before torch is imported, so that the
processes the tests start (learn-train, torchrun) inherit it too.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["OMP_NUM_THREADS"] = "1"

YCB_SAMPLE = Path(__file__).parent / "data" / "ycb_sample" / "models"


def made_once(tmp_path_factory, name: str, build: Callable[[Path], object]) -> Path:
    """The folder ``name`` that ``build(folder)`` fills, made by the first worker of the test
    run to ask for it (the others wait on its lock); a build that failed is made again."""
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # the run's folder, above each worker's own
    folder, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir(parents=True)
            build(folder)
            done.touch()
    return folder


@pytest.fixture(scope="session")
def ycb_sample() -> Path:
    return YCB_SAMPLE


#: A tiny generation job: 6 frames in 2 shards, one worker (a worker costs seconds to start).
TINY = ["--objects", "drill", "--frames", "6", "--frames-per-shard", "3",
        "--views-per-scene", "3", "--distractors", "2:3", "--workers", "1"]


def generate(out: Path, *extra: str) -> int:
    from sim.cli.generate import main

    return main([*TINY, "--out", str(out), *extra])


@pytest.fixture(scope="session")
def reference(tmp_path_factory) -> Path:
    """The tiny job's dataset (read-only: tests that change a dataset make their own)."""
    def build(root: Path) -> None:
        assert generate(root / "ds") == 0

    return made_once(tmp_path_factory, "ref", build) / "ds"


#: A drill dataset with 80 target segments in 2 shards of 40 (the learn tests).
DRILL80 = ["--objects", "drill", "--frames", "80", "--frames-per-shard", "40",
           "--views-per-scene", "20", "--distractors", "2:3", "--workers", "1"]


@pytest.fixture(scope="session")
def drill80(tmp_path_factory) -> Path:
    from sim.cli.generate import main

    def build(root: Path) -> None:
        assert main([*DRILL80, "--out", str(root / "ds")]) == 0

    return made_once(tmp_path_factory, "drill80", build) / "ds"


@pytest.fixture(scope="session")
def scan_scenes(tmp_path_factory) -> tuple[Path, Path]:
    """(registration.json, a tiny dataset whose drill is the real scan in the built-in frame)."""
    from sim.assets import builtin_asset, load_catalog
    from sim.assets.registration import REGISTRATION_FILE, register, write_registered

    def build(root: Path) -> None:
        scan, builtin = load_catalog(YCB_SAMPLE).get("drill"), builtin_asset("035_power_drill")
        reg = register(scan.mesh, builtin.mesh, samples=500)
        write_registered(YCB_SAMPLE / "035_power_drill", root / "models", reg,
                         builtin.points_hash(), scan.points_hash())
        assert generate(root / "ds", "--assets", str(root / "models")) == 0

    root = made_once(tmp_path_factory, "scan", build)
    return root / "models" / "035_power_drill" / REGISTRATION_FILE, root / "ds"


@pytest.fixture(scope="session")
def ycbv_fixture(tmp_path_factory):
    """(root, truth) of the YCB-Video fixture (tests/ycbv_fixture.py)."""
    from tests.ycbv_fixture import write_fixture

    root = tmp_path_factory.mktemp("ycbv") / "YCB_Video_Dataset"
    return root, write_fixture(root)


@pytest.fixture(params=["c", "torch"])
def backend(request):
    """Run the test with each of learn/kernels.py's backends."""
    from learn import kernels

    if request.param == "c":
        try:
            kernels._library()
        except OSError as exc:
            pytest.skip(f"no C kernels here: {exc}")
    kernels.set_backend(request.param)
    yield request.param
    kernels.set_backend("auto")


@pytest.fixture(scope="session")
def mixed(tmp_path_factory) -> Path:
    """12 frames, 6 scenes of 2 views, each scene seen by one of YCB-Video's two cameras
    (``--camera ycbv``; seed 3 draws both)."""
    from sim.cli.generate import main

    def build(root: Path) -> None:
        assert main(["--objects", "drill", "--frames", "12", "--frames-per-shard", "6",
                     "--views-per-scene", "2", "--distractors", "1:2", "--workers", "1",
                     "--seed", "3", "--camera", "ycbv", "--out", str(root / "ds")]) == 0

    return made_once(tmp_path_factory, "mixed", build) / "ds"


@pytest.fixture(scope="session")
def tiny_runs(drill80, tmp_path_factory) -> dict[str, Path]:
    """best.pt of a tiny PN and a tiny DG (width 0.25, 64 points, 1 epoch) trained on drill80,
    by arch."""
    from learn.cli import main

    def build(root: Path) -> None:
        for arch in ("pn", "dg"):
            assert main(["--data", str(drill80), "--object", "drill", "--arch", arch,
                         "--batch-size", "16", "--points", "64", "--width", "0.25",
                         "--epochs", "1", "--workers", "0", "--out", str(root / arch)]) == 0

    root = made_once(tmp_path_factory, "tiny_runs", build)
    return {arch: root / arch / "best.pt" for arch in ("pn", "dg")}
