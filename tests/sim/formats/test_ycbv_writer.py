"""YCB-Video export: the camera rule, the lists, all 21 models, compressed meta, read back by
an independent reader that picks intrinsics by sequence number as DenseFusion's loader does."""

from __future__ import annotations

import re

import cv2
import numpy as np
import pytest
import scipy.io
from scipy.spatial import cKDTree

from sim.cli.export import main as export_main
from sim.core.ycbv_classes import YCBV_CLASSES
from sim.dataset.shards import open_shard
from tests.formats_fixture import write_hand_dataset

CAM1 = (1066.778, 1067.487, 312.9869, 241.3109)
CAM2 = (1077.836, 1078.189, 323.7872, 279.6921)
CAMERAS = [1] * 61 + [2] * 2  # 63 one-frame shards: more than 60


@pytest.fixture(scope="module")
def many_shards(tmp_path_factory):
    return write_hand_dataset(tmp_path_factory.mktemp("many") / "ds", CAMERAS)


def densefusion_camera(frame_id: str):
    """DenseFusion's rule (datasets/ycb/dataset.py): camera 2 from sequence 0060 on."""
    return CAM2 if int(frame_id[:4]) >= 60 else CAM1


def read_points_xyz(path) -> np.ndarray:
    """points.xyz as DenseFusion parses it: split on single spaces, three floats a line."""
    return np.array([[float(x) for x in line.split(" ")[:3]]
                     for line in path.read_text().splitlines()])


def points_xyz_tree(model_dir) -> cKDTree:
    """The model as DenseFusion's reader has it: its points.xyz."""
    return cKDTree(read_points_xyz(model_dir / "points.xyz"))


def segment_offset_mm(root, frame_id: str, cls: int, camera, model=points_xyz_tree) -> float:
    """Median distance (mm) of a label segment, back-projected with ``camera`` and moved into
    the object frame by the meta's pose, to the model (``model(models/<name>)``, a KD-tree;
    by default of its points.xyz)."""
    base = root / "data" / frame_id
    depth = cv2.imread(f"{base}-depth.png", cv2.IMREAD_UNCHANGED)
    label = cv2.imread(f"{base}-label.png", cv2.IMREAD_UNCHANGED)
    meta = scipy.io.loadmat(f"{base}-meta.mat")
    classes = meta["cls_indexes"].flatten().astype(int)
    pose = meta["poses"][:, :, list(classes).index(cls)] if meta["poses"].ndim == 3 \
        else meta["poses"]
    fx, fy, cx, cy = camera
    v, u = np.nonzero((label == cls) & (depth > 0))
    z = depth[v, u] / meta["factor_depth"][0][0]
    cloud = np.stack([(u - cx) * z / fx, (v - cy) * z / fy, z], axis=1)
    obj = (cloud - pose[:, 3]) @ pose[:, :3]
    names = (root / "image_sets" / "classes.txt").read_text().split()
    return float(np.median(model(root / "models" / names[cls - 1]).query(obj)[0]) * 1000)


def test_more_than_60_shards_follow_the_camera_rule(many_shards, tmp_path):
    out = tmp_path / "ycbv"
    assert export_main(["--format", "ycbv", str(many_shards), str(out),
                        "--frames-per-sequence", "20"]) == 0
    sets = out / "image_sets"
    ids = (sets / "trainval.txt").read_text().split()
    assert len(ids) == 63 and all(re.fullmatch(r"\d{4}/\d{6}", i) for i in ids)
    assert sorted({i[:4] for i in ids}) == ["0000", "0001", "0002", "0003", "0060"]
    assert (sets / "keyframe.txt").read_text().split() == (sets / "val.txt").read_text().split()
    assert set((sets / "train.txt").read_text().split()) | set(
        (sets / "val.txt").read_text().split()) == set(ids)
    for fid in ids:
        K = scipy.io.loadmat(out / "data" / f"{fid}-meta.mat")["intrinsic_matrix"]
        assert np.allclose([K[0, 0], K[1, 1], K[0, 2], K[1, 2]], densefusion_camera(fid))
    # segments land on their posed model (points.xyz spacing is ~4 mm on the drill) when read
    # with the sequence's camera, and well off it with the other camera
    for fid in ("0000/000001", "0003/000001", "0060/000002"):
        for cls in (15, 10):
            assert segment_offset_mm(out, fid, cls, densefusion_camera(fid)) < 3.0
        other = CAM2 if densefusion_camera(fid) == CAM1 else CAM1
        assert segment_offset_mm(out, fid, 10, other) > 5.0


def test_frames_keep_their_order_and_content(many_shards, exported):
    out = exported
    ids = (out / "image_sets" / "trainval.txt").read_text().split()
    assert ids[:61] == [f"0000/{i:06d}" for i in range(1, 62)]
    assert ids[61:] == ["0060/000001", "0060/000002"]
    for k, fid in ((0, ids[0]), (60, ids[60]), (62, ids[62])):
        with open_shard(many_shards / f"shard-{k:05d}.h5") as h5:
            t = {n: h5["instances"][n][:] for n in ("class_id", "pose", "visible_px")}
            depth = h5["depth"][0]
        meta = scipy.io.loadmat(out / "data" / f"{fid}-meta.mat")
        np.testing.assert_array_equal(
            cv2.imread(str(out / "data" / f"{fid}-depth.png"), cv2.IMREAD_UNCHANGED), depth)
        seen = t["visible_px"] > 0
        assert meta["cls_indexes"].ravel().tolist() == t["class_id"][seen].tolist()
        np.testing.assert_allclose(np.transpose(meta["poses"], (2, 0, 1)),
                                   t["pose"][seen][:, :3, :], atol=1e-6)


@pytest.fixture(scope="module")
def exported(many_shards, tmp_path_factory):
    out = tmp_path_factory.mktemp("ycbv") / "ycbv"
    assert export_main(["--format", "ycbv", str(many_shards), str(out)]) == 0
    return out


def test_models_for_all_21_classes_in_order(exported):
    """DenseFusion opens models/<name>/points.xyz for every line of classes.txt (the 21st,
    037_scissors, comes with the catalogue's scissors)."""
    names = (exported / "image_sets" / "classes.txt").read_text().splitlines()
    assert names[:21] == [YCBV_CLASSES[i] for i in range(1, 22)]
    for name in names[:21]:
        assert read_points_xyz(exported / "models" / name / "points.xyz").shape[1] == 3
        assert (exported / "models" / name / "textured.obj").stat().st_size > 0


def test_full_precision_points_and_compressed_meta(exported):
    from sim.assets import load_catalog

    out = exported
    catalog = load_catalog(None)
    for name in ("035_power_drill", "011_banana"):
        points = read_points_xyz(out / "models" / name / "points.xyz")
        np.testing.assert_array_equal(points, catalog.get(name).model_points)  # full precision
    meta = out / "data" / "0000" / "000001-meta.mat"
    assert meta.stat().st_size < 1_000_000  # uncompressed: 3.7 MB, the vertmap alone
    mat = scipy.io.loadmat(meta)
    vertmap, pose = mat["vertmap"], mat["poses"][:, :, 0]
    depth = cv2.imread(str(meta).replace("-meta.mat", "-depth.png"), cv2.IMREAD_UNCHANGED)
    label = cv2.imread(str(meta).replace("-meta.mat", "-label.png"), cv2.IMREAD_UNCHANGED)
    v, u = np.nonzero((label == mat["cls_indexes"][0, 0]) & (depth > 0))
    z = depth[v, u] / 1e4
    fx, fy, cx, cy = CAM1
    cam = np.stack([(u - cx) * z / fx, (v - cy) * z / fy, z], axis=1)
    np.testing.assert_allclose(vertmap[v, u], (cam - pose[:, 3]) @ pose[:, :3], atol=5e-5)
    assert not vertmap[label == 0].any()


def test_other_intrinsics_warn_unless_opted_in(tmp_path, capsys):
    data = write_hand_dataset(tmp_path / "ds", [1, 0])
    assert export_main(["--format", "ycbv", str(data), str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert "neither YCB-Video camera" in err and "DenseFusion" in err and "0060-0060" in err
    assert export_main(["--format", "ycbv", str(data), str(tmp_path / "b"),
                        "--other-intrinsics-ok"]) == 0
    assert "warning" not in capsys.readouterr().err
    K = scipy.io.loadmat(tmp_path / "b" / "data" / "0060" / "000001-meta.mat")["intrinsic_matrix"]
    assert K[0, 0] == 600.0


def test_bad_options_are_one_line_errors(many_shards, tmp_path, capsys):
    assert export_main(["--format", "ycbv", str(many_shards), str(tmp_path / "x"),
                        "--frames-per-sequence", "1"]) == 2
    assert "only 0000-0059 are camera 1's; give at least 2" in capsys.readouterr().err
    assert export_main(["--format", "ycbv", str(tmp_path / "none"), str(tmp_path / "y")]) == 2
    assert "no manifest.json" in capsys.readouterr().err
