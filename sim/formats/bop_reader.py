"""Read a BOP dataset split (bop_toolkit's ``bop_datasets_format.md``): the annotated
instances of an object, their frames, masks, the occlusion factor, the models.

Layout read: ``ROOT/models/obj_NNNNNN.ply`` + ``models_info.json`` (mm; symmetries), and per
scene ``ROOT/SPLIT/SSSSSS/{scene_camera,scene_gt,scene_gt_info}.json``, ``rgb/IIIIII.{jpg,png}``
(or ``gray/``), ``depth/IIIIII.png`` (millimetres = value x depth_scale), ``mask/`` and
``mask_visib/IIIIII_GGGGGG.png``. Poses come back in metres.

Occlusion: ``trunc`` is BOP's own, ``1 - visib_fract`` (px_count_all counts the whole
silhouette on a 3x canvas; visibility by a 15 mm depth test); ``inframe`` is the paper's,
``1 - px_count_visib / in-frame silhouette``, the silhouette rendered here from the model.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from sim.assets import Asset
from sim.core.bins import OcclusionVariant
from sim.core.camera import Intrinsics

OCCLUSION_VARIANTS = ("trunc", "inframe")


class BOPError(ValueError):
    """Bad BOP input: names the first missing or unreadable path."""


@dataclass(frozen=True)
class BOPInstance:
    """One annotated instance: scene, image, position in scene_gt (gt_id), object id, pose
    (4, 4) object to camera in metres, and its scene_gt_info entry."""

    scene_id: int
    im_id: int
    gt_id: int
    obj_id: int
    pose: np.ndarray
    info: dict

    @property
    def frame_id(self) -> str:
        return f"{self.scene_id:06d}/{self.im_id:06d}"


def gt_pose(entry: dict) -> np.ndarray:
    """(4, 4) object-to-camera pose in metres of a scene_gt entry (``cam_R_m2c`` row-wise,
    ``cam_t_m2c`` in millimetres)."""
    T = np.eye(4)
    T[:3, :3] = np.reshape(entry["cam_R_m2c"], (3, 3))
    T[:3, 3] = np.asarray(entry["cam_t_m2c"], float) / 1000.0
    return T


def read_json(path: Path):
    if not path.exists():
        raise BOPError(f"{path}: missing")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise BOPError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from exc


def read_targets(path: str | Path) -> set[tuple[int, int, int]]:
    """(scene_id, im_id, obj_id) of a BOP targets file (``test_targets_bop19.json``)."""
    targets = read_json(Path(path))
    try:
        return {(int(t["scene_id"]), int(t["im_id"]), int(t["obj_id"])) for t in targets}
    except (KeyError, TypeError) as exc:
        raise BOPError(f"--targets {path}: expected a list of {{scene_id, im_id, obj_id, "
                       f"inst_count}}") from exc


class BOPSplit:
    """``ROOT/SPLIT`` of a BOP dataset."""

    def __init__(self, root: str | Path, split: str):
        self.root = Path(root)
        self.split = split
        self.dir = self.root / split
        if not self.dir.is_dir():
            raise BOPError(f"--bop {self.root} --split {split}: no folder {self.dir}")
        self.scenes = sorted(int(p.name) for p in self.dir.iterdir()
                             if p.is_dir() and p.name.isdigit())
        if not self.scenes:
            raise BOPError(f"{self.dir}: no scene folders (000000, ...)")

    def scene_file(self, scene_id: int, name: str) -> dict:
        return _scene_json(self.dir / f"{scene_id:06d}" / f"{name}.json")

    def instances(self, obj_id: int, targets: set[tuple[int, int, int]] | None = None
                  ) -> list[BOPInstance]:
        """Every annotated instance of ``obj_id`` (in the targets' images when given)."""
        out = []
        for scene in self.scenes:
            gt, info = self.scene_file(scene, "scene_gt"), self.scene_file(scene, "scene_gt_info")
            for im_key in sorted(gt, key=int):
                im = int(im_key)
                if targets is not None and (scene, im, obj_id) not in targets:
                    continue
                for g, entry in enumerate(gt[im_key]):
                    if int(entry["obj_id"]) != obj_id:
                        continue
                    out.append(BOPInstance(scene, im, g, obj_id, gt_pose(entry),
                                           info[im_key][g]))
        return out

    def camera(self, scene_id: int, im_id: int) -> tuple[np.ndarray, float]:
        """(3, 3) K and depth_scale (millimetres per depth unit) of an image."""
        cam = self.scene_file(scene_id, "scene_camera")[str(im_id)]
        return np.reshape(cam["cam_K"], (3, 3)).astype(float), float(cam["depth_scale"])

    def depth_m(self, scene_id: int, im_id: int) -> np.ndarray:
        """(H, W) float32 z-depth in metres, 0 = none."""
        path = self.dir / f"{scene_id:06d}" / "depth" / f"{im_id:06d}.png"
        depth = _imread(path, cv2.IMREAD_UNCHANGED)
        return depth.astype(np.float32) * (self.camera(scene_id, im_id)[1] / 1000.0)

    def rgb(self, scene_id: int, im_id: int) -> np.ndarray:
        """(H, W, 3) uint8 RGB (grey images repeated)."""
        folder = self.dir / f"{scene_id:06d}"
        for sub, ext in (("rgb", ".jpg"), ("rgb", ".png"), ("gray", ".png"), ("gray", ".tif")):
            path = folder / sub / f"{im_id:06d}{ext}"
            if path.exists():
                return np.ascontiguousarray(_imread(path, cv2.IMREAD_COLOR)[..., ::-1])
        raise BOPError(f"{folder}/rgb/{im_id:06d}.jpg (or .png, gray/): missing")

    def mask_visib(self, inst: BOPInstance) -> np.ndarray:
        path = (self.dir / f"{inst.scene_id:06d}" / "mask_visib"
                / f"{inst.im_id:06d}_{inst.gt_id:06d}.png")
        return _imread(path, cv2.IMREAD_GRAYSCALE) > 0

    def occlusion(self, instances: list[BOPInstance], variant: OcclusionVariant,
                  models: dict[int, Asset] | None = None) -> np.ndarray:
        """(N,) O of the instances: ``trunc`` from visib_fract, ``inframe`` by rendering each
        model alone at its pose (needs ``models``)."""
        if variant == "trunc":
            return np.array([1.0 - float(i.info["visib_fract"]) for i in instances])
        if variant == "inframe":
            return self._inframe_occlusion(instances, models)
        raise BOPError(f"--bop-occlusion {variant}: expected one of {OCCLUSION_VARIANTS}")

    def _inframe_occlusion(self, instances, models) -> np.ndarray:
        from sim.annotate.occlusion import occlusion_factor
        from sim.annotate.silhouettes import Silhouettes

        silhouettes = Silhouettes(models)
        try:
            full = []
            for inst in instances:
                K, _ = self.camera(inst.scene_id, inst.im_id)
                h, w = self.depth_m(inst.scene_id, inst.im_id).shape
                counts = silhouettes.counts(Intrinsics.from_matrix(K, w, h), [inst.obj_id],
                                            inst.pose[None])
                full.append(int(counts.full_px[0]))
        finally:
            silhouettes.close()
        visible = [int(i.info["px_count_visib"]) for i in instances]
        return occlusion_factor(np.array(visible), np.array(full)).astype(float)


def load_models(root: str | Path) -> dict[int, Asset]:
    """``ROOT/models`` as assets by object id (mm -> m; symmetries from models_info.json)."""
    from sim.assets.loader import load_models_folder

    folder = Path(root) / "models"
    if not (folder / "models_info.json").exists():
        raise BOPError(f"{folder}/models_info.json: missing (not a BOP models folder)")
    return {a.class_id: a for a in load_models_folder(folder)}


@lru_cache(maxsize=64)
def _scene_json(path: Path) -> dict:
    return read_json(path)


def _imread(path: Path, flags: int) -> np.ndarray:
    img = cv2.imread(str(path), flags)
    if img is None:
        raise BOPError(f"{path}: missing or not an image")
    return img


def bop_object_id(name: str) -> int:
    """An object id from ``15``, ``obj_000015`` or a YCB-Video name or alias (``drill``): BOP's
    YCB-Video release numbers its objects as YCB-Video's classes."""
    from sim.core.ycbv_classes import YCBV_IDS, canonical_name

    text = name.removeprefix("obj_")
    if text.isdigit():
        return int(text)
    if canonical_name(name) in YCBV_IDS:
        return YCBV_IDS[canonical_name(name)]
    raise BOPError(f"--object {name}: expected an object id (15, obj_000015) or a YCB-Video "
                   "name or alias")
