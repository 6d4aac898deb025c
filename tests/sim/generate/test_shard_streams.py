"""Independent random streams: options that change only appearance or what is stored leave the
scenes, views, occluders and every O of a seed identical (docs/generating.md, "Determinism")."""

from __future__ import annotations

import h5py
import numpy as np

from sim.cli.generate import main
from sim.generate.shard import ShardStreams
from tests.conftest import generate

#: instance columns that do not depend on appearance (points come from the, maybe noisy, depth)
GEOMETRY = ("frame", "instance_id", "class_id", "pose", "visible_px", "full_px", "occlusion",
            "full_px_trunc", "occlusion_trunc", "bbox_visib", "bbox_full", "is_target",
            "occlusion_target", "attempts", "placed_occluder", "floating_occluder")


def geometry(out) -> dict[str, np.ndarray]:
    data = {}
    for path in sorted(out.glob("shard-*.h5")):
        with h5py.File(path, "r") as h5:
            data[f"{path.name}/instance"] = h5["instance"][()]
            for name in GEOMETRY:
                data[f"{path.name}/{name}"] = h5["instances"][name][()]
    return data


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def depth(out) -> np.ndarray:
    with h5py.File(out / "shard-00000.h5", "r") as h5:
        return h5["depth"][()]


def test_streams_differ_by_purpose_and_shard():
    a, b = ShardStreams.spawn(0, 0), ShardStreams.spawn(0, 1)
    firsts = [g.integers(2**62) for g in a] + [g.integers(2**62) for g in b]
    assert len(set(firsts)) == 2 * len(ShardStreams._fields)
    assert ShardStreams.spawn(0, 0).scene.integers(2**62) == firsts[0]


def test_appearance_options_leave_the_scenes_alone(reference, tmp_path):
    """Lights drawn, depth noise drawn, no points drawn: each from a stream of its own."""
    out = tmp_path / "other"
    assert generate(out, "--depth-noise", "--shading", "realistic", "--modalities",
                    "rgb,depth,instance") == 0
    assert_same(geometry(reference), geometry(out))
    assert not np.array_equal(depth(reference), depth(out))  # the options did their part
    with h5py.File(out / "shard-00000.h5", "r") as h5:
        assert "points" not in h5["instances"]


def test_appearance_options_leave_controlled_occlusion_alone(tmp_path):
    args = ["--objects", "drill", "--frames", "3", "--frames-per-shard", "3",
            "--views-per-scene", "3", "--workers", "1", "--occlusion", "0.275:0.325"]
    assert main([*args, "--out", str(tmp_path / "plain")]) == 0
    assert main([*args, "--depth-noise", "--shading", "realistic", "--modalities",
                 "rgb,depth,instance", "--out", str(tmp_path / "noisy")]) == 0
    assert_same(geometry(tmp_path / "plain"), geometry(tmp_path / "noisy"))
    assert not np.array_equal(depth(tmp_path / "plain"), depth(tmp_path / "noisy"))


def test_structured_light_depth_is_the_same_with_or_without_rgb(tmp_path):
    """Its dark-surface holes come from the flat colour, rendered for it when rgb is not kept
    or is shaded: the depth does not depend on --modalities or --shading."""
    args = ["--frames", "3", "--depth-noise", "structured-light"]
    assert generate(tmp_path / "rgb", *args) == 0
    assert generate(tmp_path / "no_rgb", *args, "--modalities", "depth,instance",
                    "--shading", "realistic") == 0
    np.testing.assert_array_equal(depth(tmp_path / "rgb"), depth(tmp_path / "no_rgb"))
