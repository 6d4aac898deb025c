"""A tiny YCB-Video root written in the dataset's exact on-disk format, for the reader tests.

Frames (rendered with the built-in models, exported as the root's models/):
- 0048/000001 (camera 1): drill and banana; the drill's label pixels left of its silhouette's
  median column are cleared (an occluder of known extent), so its O is known;
- 0048/000002 (camera 1): the drill alone (N = 1: meta poses saved as 3x4, as MATLAB does);
- 0060/000001 (camera 2): banana and cracker box;
- data_syn/000001: the banana alone.
PoseCNN results for the three keyframes (perturbed poses, the ground-truth labels).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import scipy.io
from scipy.spatial.transform import Rotation

from sim.assets import builtin_asset
from sim.camera import YCBV_CAMERA_1, YCBV_CAMERA_2, Intrinsics
from sim.formats.ycbv_reader import pose_to_quat_row
from sim.render import Renderer, to_render_mesh

NAMES = {15: "035_power_drill", 10: "011_banana", 2: "003_cracker_box"}
FRAMES = {
    "0048/000001": (YCBV_CAMERA_1, [(15, (0.02, 0.01, 0.80), (0.3, -0.5, 0.2)),
                                    (10, (-0.12, 0.05, 0.9), (1.2, 0.1, -0.4))]),
    "0048/000002": (YCBV_CAMERA_1, [(15, (-0.03, 0.02, 0.7), (-0.6, 0.2, 1.0))]),
    "0060/000001": (YCBV_CAMERA_2, [(10, (0.05, -0.02, 0.75), (0.1, 1.4, 0.3)),
                                    (2, (-0.1, 0.04, 1.0), (0.2, 0.3, 0.1))]),
    "data_syn/000001": (YCBV_CAMERA_1, [(10, (0.0, 0.0, 0.6), (0.5, 0.5, 0.5))]),
}
KEYFRAMES = ["0048/000001", "0048/000002", "0060/000001"]


def pose(t, rotvec) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def write_fixture(root: Path) -> dict:
    """Write the root; returns {"poses": {frame: {class: 4x4}}, "K": {frame: 3x3},
    "drill_occlusion": O of the drill in 0048/000001 by construction}."""
    truth = {"poses": {}, "K": {}}
    for name in NAMES.values():
        folder = root / "models" / name
        folder.mkdir(parents=True)
        builtin_asset(name).mesh.export(folder / "textured.obj")
        np.savetxt(folder / "points.xyz", builtin_asset(name).model_points, fmt="%.6f")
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
    for index, frame_id in enumerate(KEYFRAMES):
        objects = truth["poses"][frame_id]
        noisy = {c: pose(T[:3, 3] + rng.normal(0, 0.005, 3),
                         (Rotation.from_matrix(T[:3, :3]) * Rotation.from_rotvec(
                             rng.normal(0, 0.05, 3))).as_rotvec()) for c, T in objects.items()}
        label = cv2.imread(str(root / "data" / f"{frame_id}-label.png"), cv2.IMREAD_UNCHANGED)
        scipy.io.savemat(results / f"{index:06d}.mat", {
            "rois": np.array([[0, c, 10, 20, 200, 220, 0.9] for c in objects], float),
            "poses": np.array([pose_to_quat_row(T) for T in noisy.values()]),
            "poses_icp": np.array([pose_to_quat_row(T) for T in objects.values()]),
            "labels": label})
        truth.setdefault("posecnn", {})[frame_id] = noisy
    return truth
