"""Shared fixtures: the real YCB sample meshes, the tiny generation jobs.

Under pytest-xdist (``scripts/test.sh`` runs one worker per core) each worker computes on one
thread: torch's OpenMP threads of two workers on two cores wait on each other, which made the
training tests four times slower than run alone. Set before torch is imported, so that the
processes the tests start (learn-train, torchrun) inherit it too.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["OMP_NUM_THREADS"] = "1"

YCB_SAMPLE = Path(__file__).parent / "data" / "ycb_sample" / "models"


@pytest.fixture(scope="session")
def ycb_sample() -> Path:
    return YCB_SAMPLE


#: A tiny generation job: 6 frames in 2 shards, 2 workers.
TINY = ["--objects", "drill", "--frames", "6", "--frames-per-shard", "3",
        "--views-per-scene", "3", "--distractors", "2:3", "--workers", "2"]


def generate(out: Path, *extra: str) -> int:
    from sim.cli.generate import main

    return main([*TINY, "--out", str(out), *extra])


@pytest.fixture(scope="session")
def reference(tmp_path_factory) -> Path:
    """The tiny job's dataset (read-only: tests that change a dataset make their own)."""
    out = tmp_path_factory.mktemp("ref") / "ds"
    assert generate(out) == 0
    return out


#: A drill dataset with 80 target segments in 2 shards of 40 (the learn tests).
DRILL80 = ["--objects", "drill", "--frames", "80", "--frames-per-shard", "40",
           "--views-per-scene", "20", "--distractors", "2:3", "--workers", "2"]


@pytest.fixture(scope="session")
def drill80(tmp_path_factory) -> Path:
    from sim.cli.generate import main

    out = tmp_path_factory.mktemp("drill80") / "ds"
    assert main([*DRILL80, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def scan_scenes(tmp_path_factory) -> tuple[Path, Path]:
    """(registration.json, a tiny dataset whose drill is the real scan in the built-in frame)."""
    from sim.assets import builtin_asset, load_catalog
    from sim.assets.registration import REGISTRATION_FILE, register, write_registered

    root = tmp_path_factory.mktemp("scan")
    scan, builtin = load_catalog(YCB_SAMPLE).get("drill"), builtin_asset("035_power_drill")
    reg = register(scan.mesh, builtin.mesh, samples=500)
    folder = write_registered(YCB_SAMPLE / "035_power_drill", root / "models", reg,
                              builtin.points_hash(), scan.points_hash())
    data = root / "ds"
    assert generate(data, "--assets", str(root / "models")) == 0
    return folder / REGISTRATION_FILE, data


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

    out = tmp_path_factory.mktemp("mixed") / "ds"
    assert main(["--objects", "drill", "--frames", "12", "--frames-per-shard", "6",
                 "--views-per-scene", "2", "--distractors", "1:2", "--workers", "2",
                 "--seed", "3", "--camera", "ycbv", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def tiny_runs(drill80, tmp_path_factory) -> dict[str, Path]:
    """best.pt of a tiny PN and a tiny DG (width 0.25, 64 points, 1 epoch) trained on drill80,
    by arch."""
    from learn.cli import main

    runs = {}
    for arch in ("pn", "dg"):
        run = tmp_path_factory.mktemp("runs") / arch
        assert main(["--data", str(drill80), "--object", "drill", "--arch", arch,
                     "--batch-size", "16", "--points", "64", "--width", "0.25",
                     "--epochs", "1", "--workers", "0", "--out", str(run)]) == 0
        runs[arch] = run / "best.pt"
    return runs
