"""BOP datasets as test and training sets: eval-run --bop and learn-train --bop on a fixture in
BOP's exact layout (written by sim-export --format bop from the tiny reference dataset and
checked here against bop_toolkit's path templates)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from eval.bop_testset import bop_test_set
from eval.cli import main as eval_main
from learn.bop_data import BOPSegments
from learn.cli import main as train_main
from learn.data import DataError, SegmentOptions
from learn.segments import Augment, visible_points
from sim.cli.export import main as export_main
from sim.dataset.shards import open_shard

TINY_NET = ["--epochs", "1", "--batch-size", "2", "--points", "64", "--width", "0.25",
            "--workers", "0", "--val-fraction", "0.5"]
DRILL = 15


@pytest.fixture(scope="module")
def bop(reference, tmp_path_factory):
    root = tmp_path_factory.mktemp("bop") / "ycbv"
    for split in ("train_pbr", "test"):
        assert export_main(["--format", "bop", str(reference), str(root), "--split", split,
                            "--frames-per-scene", "3"]) == 0
    return root


def shard_tables(reference):
    out = []
    for k in range(2):
        with open_shard(reference / f"shard-{k:05d}.h5") as h5:
            out.append({n: h5["instances"][n][:] for n in h5["instances"]})
    return out


def test_fixture_has_bop_toolkits_layout(bop):
    """Paths as bop_toolkit's dataset_params templates name them."""
    for split, ext in (("train_pbr", ".jpg"), ("test", ".png")):
        for scene in (0, 1):
            d = bop / split / f"{scene:06d}"
            for name in ("scene_camera", "scene_gt", "scene_gt_info"):
                assert json.loads((d / f"{name}.json").read_text()).keys() == {"0", "1", "2"}
            gt = json.loads((d / "scene_gt.json").read_text())
            for im, rows in gt.items():
                assert (d / "rgb" / f"{int(im):06d}{ext}").exists()
                assert (d / "depth" / f"{int(im):06d}.png").exists()
                for g in range(len(rows)):
                    for sub in ("mask", "mask_visib"):
                        assert (d / sub / f"{int(im):06d}_{g:06d}.png").exists()
    assert (bop / "models" / f"obj_{DRILL:06d}.ply").exists() and (bop / "camera.json").exists()


def test_segments_poses_and_o_are_the_shards(bop, reference):
    data = BOPSegments(bop, "train_pbr", "drill", SegmentOptions(min_points=1), Augment())
    tables = shard_tables(reference)
    expected = [(k, r) for k, t in enumerate(tables) for r in np.flatnonzero(
        (t["class_id"] == DRILL) & (t["visible_px"] > 0))]
    assert len(data.items) == len(expected)
    for item, (k, r) in zip(data.items, expected):
        t = tables[k]
        assert (item.scene_id, item.im_id) == (k, t["frame"][r])
        np.testing.assert_allclose(item.pose, t["pose"][r], atol=1e-6)
        assert 1 - item.info["visib_fract"] == pytest.approx(t["occlusion_trunc"][r], abs=1e-6)
        if t["is_target"][r]:  # stored points are a subset of the segment's
            stored = t["points"][t["points_offsets"][r]:t["points_offsets"][r + 1]]
            K, _ = data.data.camera(item.scene_id, item.im_id)
            segment = visible_points(data.data.mask_visib(item),
                                     data.data.depth_m(item.scene_id, item.im_id), K)
            assert len(stored) <= len(segment) <= t["visible_px"][r]
            assert cKDTree(segment).query(stored)[0].max() < 1e-4  # shards keep 0.1 mm


def test_train_and_eval_on_bop(bop, reference, tmp_path):
    run = tmp_path / "run"
    assert train_main(["--bop", str(bop), "--split", "train_pbr", "--object", "drill",
                       *TINY_NET, "--out", str(run)]) == 0
    targets = tmp_path / "targets.json"
    targets.write_text(json.dumps([{"scene_id": 1, "im_id": 0, "obj_id": DRILL,
                                    "inst_count": 1}]))
    tables = shard_tables(reference)
    for variant, column in (("trunc", "occlusion_trunc"), ("inframe", "occlusion")):
        out = tmp_path / variant
        assert eval_main(["--checkpoint", str(run / "best.pt"), "--bop", str(bop), "--split",
                          "test", "--object", "drill", "--bop-occlusion", variant,
                          "--out", str(out)]) == 0
        with open(out / "samples.csv") as fh:
            rows = list(csv.DictReader(fh))
        truth = {}  # frame_id "scene/im:gt_id" -> the shard's O (gt_id = row within the frame)
        for k, t in enumerate(tables):
            for r in np.flatnonzero((t["class_id"] == DRILL) & (t["visible_px"] > 0)):
                gt_id = r - np.flatnonzero(t["frame"] == t["frame"][r])[0]
                truth[f"{k:06d}/{t['frame'][r]:06d}:{gt_id}"] = t[column][r]
        assert {r["frame_id"] for r in rows} == set(truth)
        for r in rows:
            assert float(r["occlusion"]) == pytest.approx(truth[r["frame_id"]], abs=2e-3)
    out = tmp_path / "targets"
    assert eval_main(["--checkpoint", str(run / "best.pt"), "--bop", str(bop), "--split",
                      "test", "--targets", str(targets), "--object", "drill",
                      "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["cases"] == 1


def test_bop_models_are_not_the_original_frames(bop, reference, tmp_path, capsys):
    """A checkpoint trained in the catalogue's (YCB-Video) frame is refused on BOP models."""
    run = tmp_path / "run"
    assert train_main(["--data", str(reference), "--object", "drill", *TINY_NET,
                       "--out", str(run)]) == 0
    capsys.readouterr()
    assert eval_main(["--checkpoint", str(run / "best.pt"), "--bop", str(bop), "--split",
                      "test", "--object", "drill", "--out", str(tmp_path / "r")]) == 2
    assert "trained for 035_power_drill, but the test object is obj_000015" in \
        capsys.readouterr().err


def test_bad_bop_input_is_a_one_line_error(bop, tmp_path, capsys):
    assert train_main(["--bop", str(bop), "--split", "train_real", "--object", "drill",
                       *TINY_NET, "--out", str(tmp_path / "x")]) == 2
    assert "no folder" in capsys.readouterr().err
    assert eval_main(["--checkpoint", "x.pt", "--bop", str(bop), "--object", "nothing",
                      "--out", str(tmp_path / "y")]) == 2
    assert "--object nothing: expected an object id" in capsys.readouterr().err


def test_bop_test_set_has_every_segmented_instance_with_its_pose_and_o(bop, reference):
    """bop_test_set's cases, against the shards: the drill instances with visible pixels, at
    their poses, O as 1 - visib_fract (truncation-aware) or the in-frame O."""
    tables = shard_tables(reference)
    expected = [(k, r) for k, t in enumerate(tables) for r in np.flatnonzero(
        (t["class_id"] == DRILL) & (t["visible_px"] > 0))]
    for variant, column in (("trunc", "occlusion_trunc"), ("inframe", "occlusion")):
        test = bop_test_set(bop, "train_pbr", "drill", occlusion=variant)
        assert len(test.cases) == len(expected) and test.skipped == {"not segmented": 0}
        for case, (k, r) in zip(test.cases, expected):
            np.testing.assert_allclose(case.pose, tables[k]["pose"][r], atol=1e-6)
            assert case.occlusion == pytest.approx(tables[k][column][r], abs=2e-3)
            np.testing.assert_allclose(case.translation, case.pose[:3, 3])
    with pytest.raises(DataError, match="--translation bogus"):
        bop_test_set(bop, "train_pbr", "drill", translation="bogus")
