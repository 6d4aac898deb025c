"""Write a synthetic dataset in the YCB-Video layout (``sim-export --format ycbv``).

Shard k becomes sequence k (``data/%04d/``), its frames ``%06d`` from 1. Colour PNG, 16-bit
depth PNG with factor_depth 10000, uint8 label PNG with class ids (the support and background
are 0), ``-meta.mat`` with YCB-Video's fields (poses 3x4xN, cls_indexes Nx1, intrinsic_matrix,
factor_depth, center, rotation_translation_matrix, vertmap) for the objects visible in the
frame; ``models/`` with the objects used; ``image_sets/keyframe.txt`` (the last fifth of the
sequences, at least one), ``train.txt`` (the rest) and ``classes.txt``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import scipy.io
from tqdm import tqdm

from sim.assets import load_catalog
from sim.catalog import YCBV_CLASSES
from sim.shards import open_shard


def export_ycbv(dataset: Path, out: Path, keyframe_fraction: float = 0.2) -> int:
    """Export every frame of ``dataset`` to ``out``; returns the number of frames."""
    manifest = json.loads((dataset / "manifest.json").read_text())
    catalog = load_catalog(manifest["config"].get("assets"))
    shards = sorted(dataset.glob("shard-*.h5"))
    n_key = max(1, int(round(keyframe_fraction * len(shards))))
    lists: dict[str, list[str]] = {"train": [], "keyframe": []}
    used: set[int] = set()
    frames = 0
    for seq, path in enumerate(tqdm(shards, desc="sim-export", unit="shard")):
        with open_shard(path) as h5:
            K = np.asarray(h5.attrs["K"], float)
            factor = 1.0 / float(h5.attrs["depth_scale"])
            t = {k: h5["instances"][k][:] for k in h5["instances"] if not k.startswith("points")}
            folder = out / "data" / f"{seq:04d}"
            folder.mkdir(parents=True, exist_ok=True)
            for f in range(h5["depth"].shape[0]):
                rows = np.flatnonzero((t["frame"] == f) & (t["visible_px"] > 0))
                used.update(int(c) for c in t["class_id"][rows])
                base = folder / f"{f + 1:06d}"
                _write_frame(base, h5, f, t, rows, K, factor)
                lists["keyframe" if seq >= len(shards) - n_key else "train"].append(
                    f"{seq:04d}/{f + 1:06d}")
                frames += 1
    sets = out / "image_sets"
    sets.mkdir(parents=True, exist_ok=True)
    for name, ids in lists.items():
        (sets / f"{name}.txt").write_text("".join(f"{i}\n" for i in ids))
    classes = {int(k): v for k, v in manifest["classes"].items()}
    names = [classes.get(i, YCBV_CLASSES.get(i, f"class_{i}")) for i in range(1, max(classes) + 1)]
    (sets / "classes.txt").write_text("".join(f"{n}\n" for n in names))
    for cid in sorted(used):
        asset = catalog.get(classes[cid])
        folder = out / "models" / asset.name
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        asset.mesh.export(folder / "textured.obj")
        np.savetxt(folder / "points.xyz", asset.model_points, fmt="%.6f")
    return frames


def _write_frame(base: Path, h5, f: int, t: dict, rows: np.ndarray, K: np.ndarray,
                 factor: float) -> None:
    instance = h5["instance"][f]
    depth = h5["depth"][f]
    lut = np.zeros(256, np.uint8)
    lut[t["instance_id"][rows]] = t["class_id"][rows]
    label = lut[instance]
    if "rgb" in h5:
        cv2.imwrite(f"{base}-color.png", cv2.cvtColor(h5["rgb"][f], cv2.COLOR_RGB2BGR))
    cv2.imwrite(f"{base}-depth.png", depth)
    cv2.imwrite(f"{base}-label.png", label)
    poses = t["pose"][rows].astype(np.float64)
    centre = poses[:, :3, 3] @ K.T
    vertmap = np.zeros((*depth.shape, 3), np.float32)
    for r, T in zip(rows, poses):
        mask = (instance == t["instance_id"][r]) & (depth > 0)
        v, u = np.nonzero(mask)
        z = depth[v, u] / factor
        cam = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)
        vertmap[v, u] = (cam - T[:3, 3]) @ T[:3, :3]  # camera -> object coordinates
    scipy.io.savemat(f"{base}-meta.mat", {
        "poses": np.transpose(poses[:, :3, :], (1, 2, 0)),
        "cls_indexes": t["class_id"][rows].astype(np.float64).reshape(-1, 1),
        "intrinsic_matrix": K,
        "factor_depth": np.array([[factor]]),
        "center": centre[:, :2] / centre[:, 2:],
        "rotation_translation_matrix": np.eye(4)[:3],
        "vertmap": vertmap,
    })
