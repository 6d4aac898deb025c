"""BOP export read back by an independent reader (plain json, cv2 PNG, PLY parsed by hand):
the shards' poses, masks and O, bop_toolkit's gt_info rules, models in millimetres."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from scipy.spatial.distance import pdist

from sim.assets import load_catalog
from sim.cli.export import main as export_main
from sim.dataset.shards import open_shard
from tests.formats_fixture import write_hand_dataset

CAMERAS = [1, 1, 2]


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    """The same frames twice: with the amodal modality and without (masks re-rendered)."""
    root = tmp_path_factory.mktemp("bop")
    return {amodal: write_hand_dataset(root / f"ds{int(amodal)}", CAMERAS, amodal=amodal)
            for amodal in (True, False)}


@pytest.fixture(scope="module")
def exports(shards, tmp_path_factory):
    root = tmp_path_factory.mktemp("bop_out")
    out = {}
    for amodal, ds in shards.items():
        out[amodal] = root / f"ycbv{int(amodal)}"
        assert export_main(["--format", "bop", str(ds), str(out[amodal]),
                            "--frames-per-scene", "2"]) == 0
    return out


def load(path):
    with open(path) as fh:
        return json.load(fh)


def read_ply(path):
    """(V, 3) vertices and (F, 3) faces of an ASCII PLY, parsed by hand."""
    lines = path.read_text().splitlines()
    assert lines[0] == "ply" and lines[1].startswith("format ascii")
    counts, props, end = {}, [], lines.index("end_header")
    for line in lines[:end]:
        words = line.split()
        if words[0] == "element":
            counts[words[1]] = int(words[2])
        elif words[0] == "property" and len(counts) == 1:
            props.append(words[-1])
    body = lines[end + 1:]
    nv = counts["vertex"]
    vert = np.array([[float(x) for x in line.split()] for line in body[:nv]])
    faces = np.array([[int(x) for x in line.split()[1:4]] for line in body[nv:nv + counts["face"]]])
    assert props[:3] == ["x", "y", "z"] and "nx" in props
    return vert[:, :3], faces


def shard_rows(ds, k):
    with open_shard(ds / f"shard-{k:05d}.h5") as h5:
        t = {n: h5["instances"][n][:] for n in h5["instances"]}
        return t, h5["instance"][0], h5["depth"][0], np.asarray(h5["K"][0])


def frames(out):
    """(k, scene folder, im_id) of every exported frame, in shard order (2 per scene)."""
    return [(k, out / "train_pbr" / f"{k // 2:06d}", k % 2) for k in range(len(CAMERAS))]


def test_layout_poses_masks_and_o_read_back(shards, exports):
    ds, out = shards[True], exports[True]
    assert sorted(p.name for p in (out / "train_pbr").iterdir()) == ["000000", "000001"]
    for k, scene, im in frames(out):
        t, instance, depth, K = shard_rows(ds, k)
        cam = load(scene / "scene_camera.json")[str(im)]
        gt = load(scene / "scene_gt.json")[str(im)]
        info = load(scene / "scene_gt_info.json")[str(im)]
        np.testing.assert_allclose(np.reshape(cam["cam_K"], (3, 3)), K)
        depth_png = cv2.imread(str(scene / "depth" / f"{im:06d}.png"), cv2.IMREAD_UNCHANGED)
        np.testing.assert_allclose(depth_png * cam["depth_scale"], depth * 1e-4 * 1000, atol=1e-6)
        assert cv2.imread(str(scene / "rgb" / f"{im:06d}.jpg")).shape == (480, 640, 3)
        assert len(gt) == len(info) == len(t["instance_id"])
        for g, row in enumerate(gt):
            assert row["obj_id"] == t["class_id"][g]
            np.testing.assert_allclose(np.reshape(row["cam_R_m2c"], (3, 3)), t["pose"][g, :3, :3],
                                       atol=1e-6)
            np.testing.assert_allclose(np.array(row["cam_t_m2c"]) / 1000, t["pose"][g, :3, 3],
                                       atol=1e-7)
            mask = cv2.imread(str(scene / "mask" / f"{im:06d}_{g:06d}.png"), 0)
            visib = cv2.imread(str(scene / "mask_visib" / f"{im:06d}_{g:06d}.png"), 0)
            assert set(np.unique(mask)) <= {0, 255} and set(np.unique(visib)) <= {0, 255}
            np.testing.assert_array_equal(visib > 0, instance == t["instance_id"][g])
            assert np.count_nonzero(mask) == t["full_px"][g]
            assert not np.any((visib > 0) & (mask == 0))  # visible part inside the silhouette
            i = info[g]
            assert i["visib_fract"] == pytest.approx(1 - t["occlusion_trunc"][g], abs=1e-6)
            assert i["px_count_all"] == t["full_px_trunc"][g]
            assert i["px_count_visib"] == np.count_nonzero(visib)
            assert i["px_count_valid"] == np.count_nonzero((mask > 0) & (depth_png > 0))
            # the paper's in-frame O from the files alone
            in_frame = 1 - i["px_count_visib"] / np.count_nonzero(mask)
            assert in_frame == pytest.approx(t["occlusion"][g], abs=1e-6)
            ys, xs = np.nonzero(visib)
            assert i["bbox_visib"] == [xs.min(), ys.min(), xs.max() - xs.min(),
                                       ys.max() - ys.min()]  # bop_toolkit's calc_2d_bbox


def test_truncated_instance_counts_the_whole_silhouette(shards, exports):
    """The mug (row 3) is cut by the right border: px_count_all and bbox_obj reach past it."""
    for k, scene, im in frames(exports[True]):
        t, *_ = shard_rows(shards[True], k)
        mug = load(scene / "scene_gt_info.json")[str(im)][2]
        mask = cv2.imread(str(scene / "mask" / f"{im:06d}_{2:06d}.png"), 0)
        assert mug["px_count_all"] > np.count_nonzero(mask) > 0
        x, y, w, h = mug["bbox_obj"]
        assert x + w > 639 and mug["visib_fract"] < 1 - t["occlusion"][2]


def test_rendered_masks_match_the_amodal_modality(exports):
    for (_, a, im), (_, b, _) in zip(frames(exports[True]), frames(exports[False])):
        assert load(a / "scene_gt_info.json") == load(b / "scene_gt_info.json")
        for g in range(3):
            name = f"{im:06d}_{g:06d}.png"
            ma, mb = (cv2.imread(str(s / "mask" / name), 0) > 0 for s in (a, b))
            assert np.count_nonzero(ma ^ mb) <= 2


def test_models_in_millimetres_with_info(exports):
    out = exports[True]
    catalog = load_catalog(None)
    info = load(out / "models" / "models_info.json")
    camera = load(out / "camera.json")
    assert (camera["fx"], camera["width"], camera["depth_scale"]) == (1066.778, 640, 0.1)
    for name in ("035_power_drill", "052_extra_large_clamp", "024_bowl"):
        asset = catalog.get(name)
        v, f = read_ply(out / "models" / f"obj_{asset.class_id:06d}.ply")
        np.testing.assert_allclose(v / 1000, asset.mesh.vertices, atol=1e-6)
        entry = info[str(asset.class_id)]
        assert entry["diameter"] == pytest.approx(pdist(v).max(), rel=1e-6)
        assert [entry[f"min_{a}"] for a in "xyz"] == pytest.approx(v.min(axis=0).tolist())
        assert [entry[f"size_{a}"] for a in "xyz"] == pytest.approx(np.ptp(v, axis=0).tolist())
    clamp = info[str(catalog.get("052_extra_large_clamp").class_id)]
    R = np.reshape(clamp["symmetries_discrete"][0], (4, 4))[:3, :3]
    np.testing.assert_allclose(R, catalog.get("052_extra_large_clamp").symmetry.discrete[1],
                               atol=1e-9)
    bowl = info[str(catalog.get("024_bowl").class_id)]
    assert "symmetries_discrete" not in bowl
    np.testing.assert_allclose(bowl["symmetries_continuous"][0]["axis"], [0, 0, 1], atol=1e-9)


def test_bad_split_is_a_one_line_error(shards, tmp_path, capsys):
    assert export_main(["--format", "bop", str(shards[True]), str(tmp_path / "x"),
                        "--split", "a/b"]) == 2
    assert "--split: expected a folder name" in capsys.readouterr().err
    assert export_main(["--format", "bop", str(shards[True]), str(tmp_path / "y"),
                        "--frames-per-scene", "0"]) == 2
    assert "--frames-per-scene: expected a positive count" in capsys.readouterr().err
    assert not (tmp_path / "y").exists()
