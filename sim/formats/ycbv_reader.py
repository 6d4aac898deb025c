"""Read YCB-Video: its frames, lists, models and PoseCNN results (docs/design.md, "YCB-Video
and BOP facts"); the occlusion factor of its objects is computed in sim/formats/ycbv_occlusion.py.

Layout of a root: ``data/SSSS/FFFFFF-{color,depth,label}.png`` and ``-meta.mat``;
``data_syn/NNNNNN-*`` (synthetic frames); ``models/<name>/textured.obj`` and ``points.xyz``;
``image_sets/{train,val,keyframe}.txt``; PoseCNN's ``results_PoseCNN_RSS2018/%06d.mat``
numbered by the 0-based line of keyframe.txt. Frame ids are written as in the lists
(``0048/000001``; ``data_syn/000123`` for synthetic frames).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import scipy.io
from scipy.spatial.transform import Rotation

from sim.core.ycbv_classes import YCBV_CLASSES

SUFFIXES = ("-color.png", "-depth.png", "-label.png", "-meta.mat")


class YCBVError(ValueError):
    """Bad YCB-Video input: names the first missing or unreadable path and how many."""


@dataclass
class YCBVFrame:
    """One frame.

    color : (H, W, 3) uint8 RGB.  depth : (H, W) float32 metres (0 = none).
    label : (H, W) uint8 class ids (0 = background).
    poses : (N, 4, 4) float64 object to camera.  class_ids : (N,) int.
    K : (3, 3) intrinsics of this frame (camera 1 or 2).
    """

    frame_id: str
    color: np.ndarray
    depth: np.ndarray
    label: np.ndarray
    poses: np.ndarray
    class_ids: np.ndarray
    K: np.ndarray
    factor_depth: float

    def pose_of(self, class_id: int) -> np.ndarray | None:
        rows = np.flatnonzero(self.class_ids == class_id)
        return self.poses[rows[0]] if len(rows) else None


def read_meta(path: Path) -> dict:
    """``-meta.mat`` as arrays: poses (N, 4, 4), class_ids (N,), K (3, 3), factor_depth."""
    try:
        mat = scipy.io.loadmat(path)
    except Exception as exc:
        raise YCBVError(f"{path}: cannot read meta.mat ({exc.__class__.__name__})") from exc
    poses = np.asarray(mat["poses"], float)
    if poses.ndim == 2:  # MATLAB drops the trailing axis when N = 1
        poses = poses[:, :, None]
    n = poses.shape[2]
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :] = np.transpose(poses, (2, 0, 1))
    return {"poses": T, "class_ids": np.asarray(mat["cls_indexes"]).astype(int).ravel(),
            "K": np.asarray(mat["intrinsic_matrix"], float),
            "factor_depth": float(np.asarray(mat["factor_depth"]).ravel()[0])}


class YCBVideo:
    """A YCB-Video root folder."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not self.root.is_dir():
            raise YCBVError(f"--ycbv {self.root}: no such folder")

    # -- lists ------------------------------------------------------------------------------
    def frame_list(self, name: str) -> list[str]:
        """Frame ids of ``train``, ``val``, ``keyframe`` (image_sets/NAME.txt), ``data_syn``
        (every synthetic frame), or any list file path."""
        if name == "data_syn":
            syn = self.root / "data_syn"
            if not syn.is_dir():
                raise YCBVError(f"{syn}: no such folder")
            return sorted(f"data_syn/{p.name[:-len('-meta.mat')]}"
                          for p in syn.glob("*-meta.mat"))
        path = Path(name) if Path(name).suffix == ".txt" else \
            self.root / "image_sets" / f"{name}.txt"
        if not path.exists():
            raise YCBVError(f"{path}: frame list not found")
        return [line.strip() for line in path.read_text().splitlines() if line.strip()]

    def check_frames(self, ids: list[str]) -> None:
        """Raise YCBVError naming the first missing file and how many frames miss files."""
        missing = [(i, p) for i in ids for p in self.frame_paths(i) if not p.exists()]
        if missing:
            frames = len({i for i, _ in missing})
            raise YCBVError(f"{missing[0][1]}: missing ({frames} of {len(ids)} frames miss "
                            f"files, {len(missing)} files in all)")

    def frame_paths(self, frame_id: str) -> list[Path]:
        base = self.root / frame_id if frame_id.startswith("data_syn/") else \
            self.root / "data" / frame_id
        return [base.with_name(base.name + s) for s in SUFFIXES]

    # -- frames -----------------------------------------------------------------------------
    def read_frame(self, frame_id: str) -> YCBVFrame:
        color_p, depth_p, label_p, meta_p = self.frame_paths(frame_id)
        meta = read_meta(meta_p)
        color = _imread(color_p, cv2.IMREAD_COLOR)[..., ::-1]
        depth = _imread(depth_p, cv2.IMREAD_UNCHANGED)
        label = _imread(label_p, cv2.IMREAD_UNCHANGED)
        if depth.dtype != np.uint16:
            raise YCBVError(f"{depth_p}: expected a 16-bit depth PNG, got {depth.dtype}")
        return YCBVFrame(frame_id, np.ascontiguousarray(color),
                         depth.astype(np.float32) / meta["factor_depth"], label.astype(np.uint8),
                         meta["poses"], meta["class_ids"], meta["K"], meta["factor_depth"])

    def frames_with(self, frame_ids: list[str], class_id: int) -> tuple[list[str], int]:
        """The frames whose meta lists ``class_id``, and how many were skipped without it."""
        kept = [f for f in frame_ids if class_id in read_meta(self.frame_paths(f)[3])[
            "class_ids"]]
        return kept, len(frame_ids) - len(kept)

    def models_dir(self) -> Path:
        return self.root / "models"

    def model_name(self, class_id: int) -> str:
        """Model folder name of a class: image_sets/classes.txt when present (line i is class
        i + 1), else YCB-Video's own list."""
        classes = self.root / "image_sets" / "classes.txt"
        if classes.exists():
            names = [n.strip() for n in classes.read_text().splitlines() if n.strip()]
            if 1 <= class_id <= len(names):
                return names[class_id - 1]
        return YCBV_CLASSES[class_id]


def _imread(path: Path, flags: int) -> np.ndarray:
    img = cv2.imread(str(path), flags)
    if img is None:
        raise YCBVError(f"{path}: missing or not an image")
    return img


@dataclass
class PoseCNNResult:
    """PoseCNN's output for one keyframe: labels (H, W) class map, per detection class_ids
    (D,), boxes (D, 4) x1 y1 x2 y2, poses and poses_icp (D, 4, 4) object to camera."""

    labels: np.ndarray
    class_ids: np.ndarray
    boxes: np.ndarray
    poses: np.ndarray
    poses_icp: np.ndarray

    def pose_of(self, class_id: int, icp: bool = False) -> np.ndarray | None:
        rows = np.flatnonzero(self.class_ids == class_id)
        return (self.poses_icp if icp else self.poses)[rows[0]] if len(rows) else None


def read_posecnn(results_dir: str | Path, index: int) -> PoseCNNResult:
    """``results_PoseCNN_RSS2018/%06d.mat`` for the keyframe on line ``index`` (0-based)."""
    path = Path(results_dir) / f"{index:06d}.mat"
    if not path.exists():
        raise YCBVError(f"{path}: PoseCNN result not found")
    mat = scipy.io.loadmat(path)
    rois = np.atleast_2d(np.asarray(mat["rois"], float))
    return PoseCNNResult(np.asarray(mat["labels"]).astype(np.uint8), rois[:, 1].astype(int),
                         rois[:, 2:6], _quat_poses(mat["poses"]), _quat_poses(mat["poses_icp"]))


def _quat_poses(rows) -> np.ndarray:
    """(D, 7) quaternion w x y z, translation -> (D, 4, 4)."""
    rows = np.atleast_2d(np.asarray(rows, float))
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    if len(rows):
        T[:, :3, :3] = Rotation.from_quat(rows[:, [1, 2, 3, 0]]).as_matrix()
        T[:, :3, 3] = rows[:, 4:7]
    return T


def pose_to_quat_row(T: np.ndarray) -> np.ndarray:
    """(4, 4) pose -> (7,) quaternion w x y z, translation (PoseCNN's layout)."""
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    return np.array([w, x, y, z, *T[:3, 3]])
