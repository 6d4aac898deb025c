"""Benchmark definitions: their parts, selection by object, digests of their scene files."""

from __future__ import annotations

import pytest

from sim.bench.definition import Benchmark, BenchmarkPart, benchmark
from sim.core.errors import ConfigError


def test_occ_v1_holds_four_objects_natural_and_controlled_parts():
    bench = benchmark("rotsim-occ-v1")
    assert bench.objects == ["035_power_drill", "019_pitcher_base", "011_banana",
                             "052_extra_large_clamp"]
    drill = bench.select("drill")
    assert [p.name for p in drill[:3]] == ["natural-random", "natural-table", "natural-bin"]
    levels = [p.level for p in drill if p.level is not None]
    assert levels == pytest.approx([k / 10 for k in range(10)])
    seeds = [p.options["seed"] for p in bench.parts]
    assert len(set(seeds)) == len(seeds)  # no two parts share their scenes
    config = drill[3].config("out")
    assert config.occlusion == (0.0, 0.025) and config.occluder == "resting"
    assert config.camera == "ycbv" and drill[0].config("out").support == "random"


def test_unknown_names_are_one_line_errors():
    with pytest.raises(ConfigError, match="expected one of rotsim-occ-v1"):
        benchmark("occ-v0")
    with pytest.raises(ConfigError, match="^--only mug: rotsim-occ-v1 holds"):
        benchmark("rotsim-occ-v1").select("mug")


def test_the_digest_follows_the_scene_files(tmp_path):
    parts = (BenchmarkPart("035_power_drill", "a", None),
             BenchmarkPart("035_power_drill", "b", 0.3))
    bench = Benchmark("tiny", parts, tmp_path)
    with pytest.raises(ConfigError, match="scene file .* is missing"):
        bench.digest()
    for part in parts:
        bench.scene_file(part).parent.mkdir(parents=True, exist_ok=True)
        bench.scene_file(part).write_bytes(part.name.encode())
    first = bench.digest()
    assert bench.label() == f"tiny@{first}" and len(first) == 16
    bench.scene_file(parts[1]).write_bytes(b"other")
    assert bench.digest() != first


def test_the_shipped_benchmark_has_its_files_and_expectations():
    bench = benchmark("rotsim-occ-v1")
    files = [bench.scene_file(p) for p in bench.parts]
    assert all(f.is_file() for f in files)
    assert sum(f.stat().st_size for f in files) < 5e6
    from sim.bench.expected import read_expected

    digest, parts = read_expected(bench.folder / "expected.json")
    assert digest == bench.digest()
    assert {p.key: p.options["frames"] for p in bench.parts} == {k: len(v) for k, v in
                                                                 parts.items()}
