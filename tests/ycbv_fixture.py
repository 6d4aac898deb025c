"""A tiny YCB-Video root written in the dataset's exact on-disk format, for the reader tests.

Frames (rendered with the built-in models, exported as the root's models/), each meta with its
own camera's intrinsic_matrix (sequences before 0060 use camera 1, 0060 and later camera 2):
- 0048/000001 (camera 1): drill and banana; the drill's label pixels left of its silhouette's
  median column are cleared (an occluder of known extent), so its O is known;
- 0060/000001 (camera 2): banana and cracker box (right after a camera-1 frame with the banana
  in keyframe.txt: the same model rendered with two intrinsics in a row);
- 0048/000002 (camera 1): the drill alone (N = 1: meta poses saved as 3x4, as MATLAB does);
- 0050/000001 (camera 1): the extra large clamp (2-fold symmetric) alone, unoccluded, its label
  dilated by DILATE px beyond its silhouette, so its O comes out below 0;
- 0061/000001 (camera 2): drill, cracker box and banana; the drill's label cut to its first
  TINY_SEGMENT pixels (a segment under 32 points, O close to 1), the banana's cleared (listed
  in the meta, no label pixel);
- data_syn/000001: the banana alone.
models/models_info.json declares the clamp's symmetry in its model frame (the built-in shape's,
not the real model's). PoseCNN results for the five keyframes, with the ground-truth labels:
poses perturbed, ICP poses exact; PoseCNN misses the drill in 0061/000001 (no roi, no pose, no
label pixels); its pose of the clamp (without ICP) is the truth turned by the clamp's 2-fold
symmetry.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import scipy.io
from scipy.spatial.transform import Rotation

from sim.assets import builtin_asset
from sim.core.camera import YCBV_CAMERA_1, YCBV_CAMERA_2, Intrinsics
from sim.formats.ycbv_reader import pose_to_quat_row
from sim.render.renderer import Renderer, to_render_mesh

NAMES = {15: "035_power_drill", 10: "011_banana", 2: "003_cracker_box",
         20: "052_extra_large_clamp"}
FRAMES = {
    "0048/000001": (YCBV_CAMERA_1, [(15, (0.02, 0.01, 0.80), (0.3, -0.5, 0.2)),
                                    (10, (-0.12, 0.05, 0.9), (1.2, 0.1, -0.4))]),
    "0060/000001": (YCBV_CAMERA_2, [(10, (0.05, -0.02, 0.75), (0.1, 1.4, 0.3)),
                                    (2, (-0.1, 0.04, 1.0), (0.2, 0.3, 0.1))]),
    "0048/000002": (YCBV_CAMERA_1, [(15, (-0.03, 0.02, 0.7), (-0.6, 0.2, 1.0))]),
    "0050/000001": (YCBV_CAMERA_1, [(20, (0.01, -0.02, 0.65), (0.4, 0.9, -0.3))]),
    "0061/000001": (YCBV_CAMERA_2, [(15, (0.04, 0.03, 0.85), (1.0, -0.4, 0.6)),
                                    (2, (-0.12, -0.05, 1.1), (-0.3, 0.2, 0.4)),
                                    (10, (0.15, 0.1, 0.9), (0.7, 0.2, -0.5))]),
    "data_syn/000001": (YCBV_CAMERA_1, [(10, (0.0, 0.0, 0.6), (0.5, 0.5, 0.5))]),
}
KEYFRAMES = ["0048/000001", "0060/000001", "0048/000002", "0050/000001", "0061/000001"]
DILATE = 2  # px the clamp's label grows beyond its silhouette in 0050/000001
TINY_SEGMENT = 20  # label pixels left of the drill in 0061/000001
MISSED = ("0061/000001", 15)  # PoseCNN's missed detection


def pose(t, rotvec) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def write_fixture(root: Path) -> dict:
    """Write the root; returns {"poses": {frame: {class: 4x4}}, "K": {frame: 3x3},
    "drill_occlusion": O of the drill in 0048/000001 by construction, "clamp_occlusion": the
    clamp's in 0050/000001 (below 0), "tiny_occlusion": the drill's in 0061/000001,
    "posecnn": {frame: {class: 4x4}} (without ICP; the missed detection absent)}."""
    truth = {"poses": {}, "K": {}}
    for name in NAMES.values():
        folder = root / "models" / name
        folder.mkdir(parents=True)
        builtin_asset(name).mesh.export(folder / "textured.obj")
        np.savetxt(folder / "points.xyz", builtin_asset(name).model_points, fmt="%.6f")
    # the clamp's symmetry in its (built-in) model frame, BOP style beside the models
    (root / "models" / "models_info.json").write_text(json.dumps(
        {NAMES[20]: builtin_asset(NAMES[20]).symmetry.to_bop()}))
    for frame_id, (cam, objects) in FRAMES.items():
        K = Intrinsics(*cam)
        poses = [pose(t, r) for _, t, r in objects]
        cids = [c for c, _, _ in objects]
        with Renderer(K) as renderer:
            nodes = [renderer.add(to_render_mesh(builtin_asset(NAMES[c]).mesh), T)
                     for c, T in zip(cids, poses)]
            rgb = renderer.rgb(np.eye(4))
            instance, depth = renderer.instances(np.eye(4), nodes)
        label = np.zeros_like(instance)
        for i, c in enumerate(cids):
            label[instance == i + 1] = c
        if frame_id == "0048/000001":
            full = np.count_nonzero(label == 15)
            cols = np.nonzero(label == 15)[1]
            label[(label == 15) & (np.arange(K.width)[None, :] < np.median(cols))] = 0
            truth["drill_occlusion"] = 1.0 - np.count_nonzero(label == 15) / full
        if frame_id == "0050/000001":
            full = np.count_nonzero(label == 20)
            grown = cv2.dilate((label == 20).astype(np.uint8), np.ones((3, 3), np.uint8),
                               iterations=DILATE)
            label[grown > 0] = 20
            truth["clamp_occlusion"] = 1.0 - np.count_nonzero(label == 20) / full
        if frame_id == "0061/000001":
            full = np.count_nonzero(label == 15)
            v, u = np.nonzero(label == 15)
            label[v[TINY_SEGMENT:], u[TINY_SEGMENT:]] = 0
            label[label == 10] = 0
            truth["tiny_occlusion"] = 1.0 - TINY_SEGMENT / full
        base = root / (frame_id if frame_id.startswith("data_syn") else f"data/{frame_id}")
        base.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(f"{base}-color.png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(f"{base}-depth.png", np.round(depth * 10000).astype(np.uint16))
        cv2.imwrite(f"{base}-label.png", label)
        stacked = np.stack([T[:3, :] for T in poses], axis=2)
        scipy.io.savemat(f"{base}-meta.mat", {
            "poses": stacked[:, :, 0] if len(poses) == 1 else stacked,
            "cls_indexes": np.array(cids, float).reshape(-1, 1),
            "intrinsic_matrix": K.K, "factor_depth": np.array([[10000.0]]),
            "center": np.array([K.project(T[None, :3, 3])[0] for T in poses]),
            "rotation_translation_matrix": np.eye(4)[:3],
            "vertmap": np.zeros((K.height, K.width, 3), np.float32)})
        truth["poses"][frame_id] = dict(zip(cids, poses))
        truth["K"][frame_id] = K.K
    sets = root / "image_sets"
    sets.mkdir()
    (sets / "keyframe.txt").write_text("\n".join(KEYFRAMES) + "\n")
    (sets / "train.txt").write_text("0048/000002\n0060/000001\n")
    (sets / "val.txt").write_text("0048/000001\n")
    results = root / "results_PoseCNN_RSS2018"
    results.mkdir()
    rng = np.random.default_rng(0)
    flip = np.eye(4)
    flip[:3, :3] = builtin_asset(NAMES[20]).symmetry.discrete[-1]
    for index, frame_id in enumerate(KEYFRAMES):
        objects = {c: T for c, T in truth["poses"][frame_id].items()
                   if (frame_id, c) != MISSED}
        noisy = {c: pose(T[:3, 3] + rng.normal(0, 0.005, 3),
                         (Rotation.from_matrix(T[:3, :3]) * Rotation.from_rotvec(
                             rng.normal(0, 0.05, 3))).as_rotvec()) for c, T in objects.items()}
        if 20 in objects:
            noisy[20] = objects[20] @ flip
        label = cv2.imread(str(root / "data" / f"{frame_id}-label.png"), cv2.IMREAD_UNCHANGED)
        if frame_id == MISSED[0]:
            label[label == MISSED[1]] = 0
        scipy.io.savemat(results / f"{index:06d}.mat", {
            "rois": np.array([[0, c, 10, 20, 200, 220, 0.9] for c in objects], float),
            "poses": np.array([pose_to_quat_row(T) for T in noisy.values()]),
            "poses_icp": np.array([pose_to_quat_row(T) for T in objects.values()]),
            "labels": label})
        truth.setdefault("posecnn", {})[frame_id] = noisy
    return truth
