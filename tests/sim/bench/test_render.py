"""Publish, render and check a benchmark: a tiny one made here, and a part of the shipped one."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from sim.bench.definition import Benchmark, BenchmarkPart, benchmark
from sim.bench.render import INDEX, check, publish, render

SMALL = {"frames_per_shard": 2, "views_per_scene": 2, "distractors": (2, 3)}
PARTS = (BenchmarkPart("035_power_drill", "natural", None, {**SMALL, "frames": 4, "seed": 1}),
         BenchmarkPart("035_power_drill", "O_0.30", 0.3, {**SMALL, "frames": 2, "seed": 2,
                                                 "occlusion": (0.275, 0.325),
                                                 "occluder": "resting"}))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    bench = Benchmark("tiny", PARTS, root / "package")
    publish(bench, root / "work", list(PARTS), workers=1)
    render(bench, root / "out", list(PARTS), workers=1)
    return bench, root / "out"


def test_a_render_matches_what_was_published(tiny):
    bench, out = tiny
    assert check(bench, out, list(PARTS)) is None
    # and it is the physics run that published it, array for array
    work = out.parent / "work"
    shards = sorted(work.glob("*/*/shard-*.h5"))
    assert len(shards) == 3  # natural's two and O_0.30's one
    for shard in shards:
        with h5py.File(shard, "r") as made, \
                h5py.File(out / shard.relative_to(work), "r") as again:
            for name in ("rgb", "depth", "instance", "K"):
                np.testing.assert_array_equal(made[name][()], again[name][()])
            for name, column in made["instances"].items():
                np.testing.assert_array_equal(column[()], again["instances"][name][()])
    index = json.loads((out / "035_power_drill" / INDEX).read_text())
    assert index["digest"] == bench.digest()
    assert [p["name"] for p in index["parts"]] == ["natural", "O_0.30"]


def test_a_render_is_one_test_set_grouped_by_part(tiny):
    from eval.testsets import synthetic_test_set

    _, out = tiny
    test = synthetic_test_set(out / "035_power_drill", "drill")
    assert {c.group for c in test.cases} == {"natural", "O_0.30"}
    assert sum(c.group == "O_0.30" for c in test.cases) == 2


def test_a_changed_o_is_named_by_its_frame(tiny, tmp_path):
    bench, out = tiny
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    with h5py.File(copy / "035_power_drill" / "natural" / "shard-00001.h5", "r+") as h5:
        table = h5["instances"]
        rows = (table["frame"][:] == 1) & table["is_target"][:]
        occlusion = table["occlusion"][:]
        occlusion[rows] += 0.01
        table["occlusion"][:] = occlusion
    diff = check(bench, copy, list(PARTS))
    assert (diff.part, diff.frame) == ("035_power_drill/natural", 3)
    assert "published" in diff.what
    shutil.rmtree(copy / "035_power_drill" / "O_0.30")
    shutil.copytree(out / "035_power_drill" / "natural", copy / "035_power_drill" / "natural",
                    dirs_exist_ok=True)
    assert "not rendered" in str(check(bench, copy, list(PARTS)))


def test_a_shipped_part_renders_as_published(tmp_path):
    """The reduced twin of tests/sim/bench/test_render_drill.py: one controlled level."""
    bench = benchmark("rotsim-occ-v1")
    part = [p for p in bench.select("drill") if p.name == "O_0.30"]
    render(bench, tmp_path, part, workers=1)
    assert check(bench, tmp_path, part) is None
