"""A dataset of both YCB-Video cameras (``sim-generate --camera ycbv``) exported to YCB-Video
and to BOP, read back by independent readers: DenseFusion's camera-by-sequence rule puts
every frame's segments on their posed models, and so does BOP's per-image scene_camera."""

from __future__ import annotations

import json

import cv2
import h5py
import numpy as np
import scipy.io
import trimesh
from scipy.spatial import cKDTree

from sim.cli.export import main as export_main
from tests.sim.formats.test_ycbv_writer import CAM1, CAM2, densefusion_camera
from tests.sim.formats.test_ycbv_writer import segment_offset_mm as ycbv_segment_offset_mm

MIN_PIXELS = 200  # segments smaller than this are too few points for a median
_SURFACES: dict = {}


def surface(path) -> cKDTree:
    """A model's surface, densely sampled (points.xyz's 2,620 points are 4 mm or more apart on
    the larger objects), from its mesh as trimesh reads it."""
    if path not in _SURFACES:
        mesh = trimesh.load(path, force="mesh")
        _SURFACES[path] = cKDTree(trimesh.sample.sample_surface(mesh, 200_000, seed=0)[0])
    return _SURFACES[path]


def segment_offset_mm(root, frame_id: str, cls: int, camera) -> float:
    """test_ycbv_writer's reader, against the model's surface (textured.obj) densely sampled."""
    return ycbv_segment_offset_mm(root, frame_id, cls, camera,
                                  lambda folder: surface(folder / "textured.obj"))


def shard_cameras(ds) -> list[tuple[float, float, float, float]]:
    """(fx, fy, cx, cy) of every frame, in dataset order, read with h5py."""
    out = []
    for path in sorted(ds.glob("shard-*.h5")):
        with h5py.File(path, "r") as h5:
            assert h5.attrs["schema"] == "rotsim.shard/2"
            for K in h5["K"][:]:
                out.append((K[0, 0], K[1, 1], K[0, 2], K[1, 2]))
    return out


def test_both_cameras_are_drawn_and_recorded(mixed):
    cams = shard_cameras(mixed)
    assert {c for c in cams} == {CAM1, CAM2}
    assert all(cams[i] == cams[i + 1] for i in range(0, 12, 2))  # one camera per scene


def test_ycbv_export_follows_the_camera_rule_and_segments_land(mixed, tmp_path):
    out = tmp_path / "ycbv"
    assert export_main(["--format", "ycbv", str(mixed), str(out),
                        "--frames-per-sequence", "2"]) == 0
    ids = (out / "image_sets" / "trainval.txt").read_text().split()
    assert len(ids) == 12
    n2 = sum(c == CAM2 for c in shard_cameras(mixed))
    assert sum(int(i[:4]) >= 60 for i in ids) == n2  # camera-2 frames from 0060, only they
    checked = 0
    for fid in ids:
        meta = scipy.io.loadmat(out / "data" / f"{fid}-meta.mat")
        K = meta["intrinsic_matrix"]
        assert np.allclose([K[0, 0], K[1, 1], K[0, 2], K[1, 2]], densefusion_camera(fid))
        label = cv2.imread(str(out / "data" / f"{fid}-label.png"), cv2.IMREAD_UNCHANGED)
        for cls in meta["cls_indexes"].flatten().astype(int):
            if np.count_nonzero(label == cls) >= MIN_PIXELS:
                assert segment_offset_mm(out, fid, cls, densefusion_camera(fid)) < 3.0, fid
                other = CAM2 if densefusion_camera(fid) == CAM1 else CAM1
                assert segment_offset_mm(out, fid, cls, other) > 5.0, fid  # the rule matters
                checked += 1
    assert checked >= 12


def test_bop_export_gives_every_image_its_camera(mixed, tmp_path):
    out = tmp_path / "bop"
    assert export_main(["--format", "bop", str(mixed), str(out), "--frames-per-scene",
                        "12"]) == 0
    scene = out / "train_pbr" / "000000"
    cameras = json.loads((scene / "scene_camera.json").read_text())
    gts = json.loads((scene / "scene_gt.json").read_text())
    checked = 0
    for im_id, want in enumerate(shard_cameras(mixed)):
        K = np.array(cameras[str(im_id)]["cam_K"]).reshape(3, 3)
        assert np.allclose([K[0, 0], K[1, 1], K[0, 2], K[1, 2]], want)
        depth_mm = cv2.imread(str(scene / "depth" / f"{im_id:06d}.png"), cv2.IMREAD_UNCHANGED
                              ) * cameras[str(im_id)]["depth_scale"]
        for gt_id, gt in enumerate(gts[str(im_id)]):
            mask = cv2.imread(str(scene / "mask_visib" / f"{im_id:06d}_{gt_id:06d}.png"),
                              cv2.IMREAD_UNCHANGED) > 0
            v, u = np.nonzero(mask & (depth_mm > 0))
            if len(u) < MIN_PIXELS:
                continue
            z = depth_mm[v, u]
            cloud = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], 1)
            R = np.array(gt["cam_R_m2c"]).reshape(3, 3)
            obj = (cloud - np.array(gt["cam_t_m2c"])) @ R  # camera -> model, millimetres
            model = surface(out / "models" / f"obj_{gt['obj_id']:06d}.ply")
            assert np.median(model.query(obj)[0]) < 3.0, (im_id, gt_id)
            checked += 1
    assert checked >= 12
