"""A target's point segment, cut the same way for training (learn/data.py, learn/bop_data.py)
and for testing (eval/testsets.py, eval/bop_testset.py).

The segment is the visible surface of an instance: the camera-frame points of its mask's pixels
that have depth (``visible_points``), or the points a shard stores for it (``stored_points``).
Training may cut it from an eroded or dilated mask with points of its surroundings mixed in
(``Augment``, ``image_segment``); the network's input is n of the points (``sample_points``)
with the translation removed (``finish``: the ground truth's or the segment's ``centroid``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, assert_never

import cv2
import h5py
import numpy as np
import torch
from scipy.spatial.transform import Rotation

from sim.core.geometry import backproject

#: the translation removed from a segment's points: the ground truth's, or their centroid
Translation = Literal["gt", "centroid"]


@dataclass(frozen=True)
class Augment:
    """Training augmentations that imitate test-time segmentation and translation errors
    (the paper's dominant error sources); all off by default.

    mask_px: erode or dilate the target mask by up to this many pixels (uniform, signed);
    bleed: fraction of the points replaced by points of whatever lies in a 7-pixel band
        around the mask (neighbouring objects, the support);
    centroid_sigma: metres, Gaussian error added to the translation that is removed.
    """

    mask_px: int = 0
    bleed: float = 0.0
    centroid_sigma: float = 0.0

    @property
    def needs_images(self) -> bool:
        return self.mask_px > 0 or self.bleed > 0


#: no augmentation: the segment as it is (the default)
NO_AUGMENT = Augment()


def visible_points(mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(P, 3) float32 camera-frame points of the (H, W) bool ``mask``'s pixels that have a
    depth (``depth_m``, metres, 0 = none), in row-major pixel order."""
    return backproject(depth_m, K, mask & (depth_m > 0))


def stored_points(points: h5py.Dataset | np.ndarray, offsets: np.ndarray,
                  row: int) -> np.ndarray:
    """(P, 3) float32 camera-frame points a shard stores for its instance ``row``: the ragged
    ``instances/points`` between ``instances/points_offsets[row]`` and ``[row + 1]`` (P = 0
    for an instance without stored points)."""
    return points[int(offsets[row]):int(offsets[row + 1])]


def centroid(points: np.ndarray) -> np.ndarray | None:
    """(3,) float64 mean of (P, 3) points, None when P = 0."""
    return points.mean(axis=0).astype(np.float64) if len(points) else None


def sample_points(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """n of the (P, 3) points at random (with replacement only when P < n)."""
    idx = rng.choice(len(points), n, replace=len(points) < n)
    return points[idx]


def finish(points: np.ndarray, pose: np.ndarray, n: int, translation: Translation,
           augment: Augment, rng: np.random.Generator, rotvec: np.ndarray | None = None
           ) -> tuple[torch.Tensor, torch.Tensor]:
    """The network's input and label: n of the points with the translation removed, and the
    (3,) axis-angle of ``pose``'s rotation (``rotvec`` when the caller has it already)."""
    pts = sample_points(points, n, rng).astype(np.float64)
    match translation:
        case "gt":
            t = pose[:3, 3]
        case "centroid":
            t = centroid(points)
        case _:
            assert_never(translation)
    if augment.centroid_sigma > 0:
        t = t + rng.normal(0.0, augment.centroid_sigma, 3)
    label = Rotation.from_matrix(pose[:3, :3]).as_rotvec() if rotvec is None else rotvec
    return torch.from_numpy((pts - t).astype(np.float32)), torch.from_numpy(
        label.astype(np.float32))


def augmented_mask(mask: np.ndarray, augment: Augment, rng: np.random.Generator) -> np.ndarray:
    """``mask`` eroded or dilated by a radius drawn from [-mask_px, mask_px] (unchanged at 0,
    or when erosion leaves nothing)."""
    r = int(rng.integers(-augment.mask_px, augment.mask_px + 1)) if augment.mask_px else 0
    if r == 0:
        return mask
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * abs(r) + 1, 2 * abs(r) + 1))
    op = cv2.dilate if r > 0 else cv2.erode
    out = op(mask.astype(np.uint8), kernel).astype(bool)
    return out if out.any() else mask


def image_segment(mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray, augment: Augment,
                  rng: np.random.Generator, n: int) -> np.ndarray:
    """The visible points of an (augmented) mask, with ``bleed`` of n of them from the band
    around it."""
    m = augmented_mask(mask, augment, rng)
    pts = visible_points(m, depth_m, K)
    if augment.bleed > 0 and len(pts):
        band = cv2.dilate(m.astype(np.uint8), np.ones((15, 15), np.uint8)).astype(bool)
        around = visible_points(band & ~m, depth_m, K)
        k = int(rng.binomial(n, augment.bleed))
        if len(around) and k:
            pts = np.concatenate([sample_points(pts, n - k, rng), sample_points(around, k, rng)])
    return pts
