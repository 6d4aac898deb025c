"""Write a synthetic dataset in BOP's scene-wise format (``sim-export --format bop``), as
BlenderProc's BOP writer produces it for ``train_pbr``.

Facts from bop_toolkit's ``bop_datasets_format.md`` and ``bop_toolkit/scripts/calc_gt_info.py`` and
BlenderProc's ``BopWriterUtility.py``::

    OUT/camera.json                       cx, cy, depth_scale, fx, fy, height, width
    OUT/models/obj_NNNNNN.ply             ASCII PLY with vertex normals, millimetres
    OUT/models/models_info.json           per obj_id: diameter, min_x/y/z, size_x/y/z (mm),
                                          symmetries_discrete (flattened 4x4, t in mm),
                                          symmetries_continuous ({axis, offset})
    OUT/SPLIT/SSSSSS/scene_camera.json    per im_id: cam_K (3x3 row-wise), depth_scale
    OUT/SPLIT/SSSSSS/scene_gt.json        per im_id: [{cam_R_m2c (row-wise), cam_t_m2c (mm),
                                          obj_id}] (one entry per instance, gt_id = position)
    OUT/SPLIT/SSSSSS/scene_gt_info.json   per im_id: [{bbox_obj, bbox_visib, px_count_all,
                                          px_count_valid, px_count_visib, visib_fract}]
    OUT/SPLIT/SSSSSS/rgb/IIIIII.jpg       (.png for splits not ending in _pbr, as bop_toolkit)
    OUT/SPLIT/SSSSSS/depth/IIIIII.png     uint16; millimetres = value x depth_scale
    OUT/SPLIT/SSSSSS/mask/IIIIII_GGGGGG.png, mask_visib/...   0 / 255

Scenes hold ``frames_per_scene`` frames (BlenderProc's chunks: 1,000), ids from 0. Every
instance of a frame is annotated, in view or not (BlenderProc annotates every object).

``gt_info``: ``px_count_all`` is the whole silhouette on a canvas three times the image (the
shard's ``full_px_trunc``), so ``visib_fract = px_count_visib / px_count_all`` equals
``1 - occlusion_trunc`` of the shard (0 when px_count_all = 0, as bop_toolkit). One difference
from bop_toolkit: ``px_count_visib`` and ``mask_visib`` are the instance's pixels in the
rendered instance image (exact), not a depth test with a 15 mm tolerance. Boxes are
bop_toolkit's ``calc_2d_bbox``: (x_min, y_min, x_max - x_min, y_max - y_min), and
[-1, -1, -1, -1] for both boxes when px_count_visib = 0; ``bbox_obj`` is not clipped to the
image. ``mask/`` is the shard's ``amodal`` modality when present, else rendered again.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from sim.annotate.amodal import decode_rle, paste_crop
from sim.annotate.silhouettes import Silhouettes
from sim.assets.class_table import CLASS_NAMES
from sim.core.camera import Intrinsics
from sim.core.errors import ExportError
from sim.core.ycbv_classes import YCBV_CLASSES
from sim.formats.dataset_frames import Dataset, DatasetFrame, ShardInfo, export_models

NO_BOX = [-1, -1, -1, -1]
JPEG_QUALITY = 95  # BlenderProc's default


@dataclass(frozen=True)
class BOPExportConfig:
    """split: the split folder (``train_pbr``, ``test``, ...); frames_per_scene: frames per
    scene folder."""

    split: str = "train_pbr"
    frames_per_scene: int = 1000

    def __post_init__(self):
        if self.frames_per_scene < 1:
            raise ExportError("--frames-per-scene: expected a positive count, got "
                              f"{self.frames_per_scene}")
        if not self.split or "/" in self.split:
            raise ExportError(f"--split: expected a folder name such as train_pbr, got "
                              f"{self.split!r}")

    @property
    def rgb_ext(self) -> str:
        return ".jpg" if self.split.endswith("_pbr") else ".png"


def bop_box(box) -> list[int]:
    """Our (x, y, w, h) pixel-count box -> bop_toolkit's (x, y, x_max - x, y_max - y)."""
    x, y, w, h = (int(v) for v in box)
    return NO_BOX if w <= 0 else [x, y, w - 1, h - 1]


def export_bop(dataset: Path, out: Path, config: BOPExportConfig = BOPExportConfig()) -> int:
    """Export every frame of ``dataset`` to ``out``; returns the number of frames."""
    data = Dataset(dataset)
    catalog = data.catalog()
    silhouettes = Silhouettes({a.class_id: a for a in (catalog.get(n) for n in catalog.names)})
    total = sum(s.frames for s in data.shards)
    scene = SceneFiles(out / config.split, config)
    try:
        with tqdm(total=total, desc="sim-export bop", unit="frame") as bar:
            for n, frame in enumerate(data.frames()):
                if n % config.frames_per_scene == 0:
                    scene.finish()
                    scene.start(n // config.frames_per_scene)
                scene.add(frame, silhouettes)
                bar.update(1)
            scene.finish()
    finally:
        silhouettes.close()
    write_camera(out / "camera.json", data.shards[0])
    write_models(out / "models", export_models(catalog, data.classes))
    return total


class SceneFiles:
    """One scene folder being written: images as they come, the JSON files at ``finish``."""

    def __init__(self, split_dir: Path, config: BOPExportConfig):
        self.split_dir = split_dir
        self.config = config
        self.folder: Path | None = None

    def start(self, scene_id: int) -> None:
        self.folder = self.split_dir / f"{scene_id:06d}"
        for sub in ("rgb", "depth", "mask", "mask_visib"):
            (self.folder / sub).mkdir(parents=True, exist_ok=True)
        self.camera, self.gt, self.gt_info = {}, {}, {}

    def finish(self) -> None:
        if self.folder is None:
            return
        for name, content in (("scene_camera", self.camera), ("scene_gt", self.gt),
                              ("scene_gt_info", self.gt_info)):
            (self.folder / f"{name}.json").write_text(json_by_id(content))
        self.folder = None

    def add(self, frame: DatasetFrame, silhouettes: Silhouettes) -> None:
        h5, f, t, rows = frame.h5, frame.index, frame.table, frame.rows
        im_id = len(self.camera)
        info = frame.shard
        depth = h5["depth"][f]
        instance = h5["instance"][f]
        if "rgb" in h5:
            params = [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY] if self.config.rgb_ext == ".jpg" \
                else []
            cv2.imwrite(str(self.folder / "rgb" / f"{im_id:06d}{self.config.rgb_ext}"),
                        cv2.cvtColor(h5["rgb"][f], cv2.COLOR_RGB2BGR), params)
        cv2.imwrite(str(self.folder / "depth" / f"{im_id:06d}.png"), depth)
        self.camera[im_id] = {"cam_K": frame.K.ravel().tolist(),
                              "depth_scale": info.depth_scale * 1000.0}
        masks = self._amodal(frame, depth.shape)
        truncated = t["full_px_trunc"][rows] > t["full_px"][rows]
        rendered = None
        if masks is None or truncated.any():
            rendered = silhouettes.counts(Intrinsics.from_matrix(frame.K, info.width, info.height),
                                          t["class_id"][rows], t["pose"][rows])
        if masks is None:
            masks = [paste_crop(*m, depth.shape) for m in rendered.masks]
        gts, infos = [], []
        for gt_id, r in enumerate(rows):
            T = t["pose"][r].astype(np.float64)
            gts.append({"cam_R_m2c": T[:3, :3].ravel().tolist(),
                        "cam_t_m2c": (T[:3, 3] * 1000.0).tolist(), "obj_id": int(t["class_id"][r])})
            visib = instance == t["instance_id"][r]
            name = f"{im_id:06d}_{gt_id:06d}.png"
            cv2.imwrite(str(self.folder / "mask" / name), masks[gt_id].astype(np.uint8) * 255)
            cv2.imwrite(str(self.folder / "mask_visib" / name), visib.astype(np.uint8) * 255)
            visible, full = int(t["visible_px"][r]), int(t["full_px_trunc"][r])
            box_obj = rendered.bbox_trunc[gt_id] if truncated[gt_id] else t["bbox_full"][r]
            infos.append({
                "bbox_obj": bop_box(box_obj) if visible > 0 else NO_BOX,
                "bbox_visib": bop_box(t["bbox_visib"][r]) if visible > 0 else NO_BOX,
                "px_count_all": full,
                "px_count_valid": int(np.count_nonzero(masks[gt_id] & (depth > 0))),
                "px_count_visib": visible,
                "visib_fract": visible / full if full > 0 else 0.0,
            })
        self.gt[im_id] = gts
        self.gt_info[im_id] = infos

    @staticmethod
    def _amodal(frame: DatasetFrame, shape) -> list[np.ndarray] | None:
        t = frame.table
        if "amodal_rle" not in t:
            return None
        off = t["amodal_offsets"]
        return [decode_rle(t["amodal_rle"][off[r]:off[r + 1]], shape) for r in frame.rows]


def json_by_id(content: dict) -> str:
    """BOP's layout: one line per image id, keys as strings in id order."""
    lines = [f'  "{k}": {json.dumps(v, sort_keys=True)}' for k, v in sorted(content.items())]
    return "{\n" + ",\n".join(lines) + "\n}\n"


def write_camera(path: Path, info: ShardInfo) -> None:
    K = info.Ks[0]  # BOP's dataset camera; every image's own is its scene_camera's cam_K
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"cx": K[0, 2], "cy": K[1, 2], "depth_scale": info.depth_scale
                                * 1000.0, "fx": K[0, 0], "fy": K[1, 1], "height": info.height,
                                "width": info.width}, indent=2, sort_keys=True) + "\n")


def write_models(folder: Path, assets) -> None:
    """``obj_NNNNNN.ply`` (mm, ASCII, vertex normals), ``models_info.json``, and our addition
    ``class_names.json`` (obj_id -> object name, which BOP's tools ignore): what lets
    ``--assets`` give these models their YCB-Video classes (sim/assets/class_table.py)."""
    folder.mkdir(parents=True, exist_ok=True)
    info = {}
    for asset in assets:
        mesh = asset.mesh.copy()
        mesh.apply_scale(1000.0)
        (folder / f"obj_{asset.class_id:06d}.ply").write_bytes(
            mesh.export(file_type="ply", encoding="ascii", vertex_normal=True))
        info[asset.class_id] = model_info(mesh, asset.symmetry)
    (folder / "models_info.json").write_text(json_by_id(info))
    # ids 1-21 are YCB-Video's classes in every class table of ours (sim/assets/class_table.py)
    (folder / CLASS_NAMES).write_text(json_by_id({a.class_id: YCBV_CLASSES.get(a.class_id, a.name)
                                                   for a in assets}))


def model_info(mesh_mm, symmetry) -> dict:
    """models_info.json's entry of a mesh in millimetres: diameter (largest vertex distance),
    the 3D box (min_*, size_*) and the symmetries (rotations about the model origin)."""
    from scipy.spatial.distance import pdist

    v = np.asarray(mesh_mm.vertices, float)
    lo, size = v.min(axis=0), v.max(axis=0) - v.min(axis=0)
    entry = {"diameter": float(pdist(np.asarray(mesh_mm.convex_hull.vertices)).max()),
             "min_x": lo[0], "min_y": lo[1], "min_z": lo[2],
             "size_x": size[0], "size_y": size[1], "size_z": size[2]}
    entry = {k: float(x) for k, x in entry.items()}
    discrete = []
    for R in symmetry.discrete[1:]:
        T = np.eye(4)
        T[:3, :3] = R
        discrete.append(T.ravel().tolist())
    if discrete:
        entry["symmetries_discrete"] = discrete
    if symmetry.axis is not None:
        entry["symmetries_continuous"] = [{"axis": np.asarray(symmetry.axis, float).tolist(),
                                           "offset": [0.0, 0.0, 0.0]}]
    return entry
