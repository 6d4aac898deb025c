"""Per-instance silhouettes, pixel counts and occlusion factors (docs/design.md).

O = 1 - lambda / mu: lambda = the instance's visible pixels in the instance image, mu = its
pixels when rendered alone at the same pose and camera. Two variants:

- in-frame (the paper's): mu counts the silhouette's pixels inside the image;
- truncation-aware: mu counts the whole silhouette, on the image plane extended by one image
  size on every side (a 3x canvas, as bop_toolkit), rendered tile by tile on the same pixel grid.

An instance with mu = 0 (nothing of it in view) has O = 1. All silhouettes of a frame come from
one pass (``Renderer.silhouettes``: depth test off, one bit per instance), plus one pass per
border tile that a truncated instance reaches.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.camera import Intrinsics
from sim.render import SILHOUETTE_BITS, Renderer
from sim.shapes import check_shape

EMPTY_BOX = (-1, -1, 0, 0)


@dataclass
class SilhouetteCounts:
    """Per instance (N,): full_px (in-frame), full_px_trunc, bbox_full (N, 4) x, y, w, h."""

    full_px: np.ndarray
    full_px_trunc: np.ndarray
    bbox_full: np.ndarray


def occlusion_factor(visible_px: np.ndarray, full_px: np.ndarray) -> np.ndarray:
    """O = 1 - visible / full per instance: (N,) pixel counts -> (N,) float32; 1 where full
    is 0."""
    check_shape(np.asarray(visible_px), "visible_px", (None,))
    check_shape(np.asarray(full_px), "full_px", np.shape(visible_px))
    visible = np.asarray(visible_px, float)
    full = np.asarray(full_px, float)
    ratio = np.divide(visible, full, out=np.zeros_like(visible), where=full > 0)
    return (1.0 - ratio).astype(np.float32)


def projected_boxes(K: Intrinsics, hulls_cam: Sequence[np.ndarray]) -> np.ndarray:
    """(N, 4) float pixel boxes (u0, v0, u1, v1) of convex hull vertices in the camera frame.

    A hull that reaches behind the near plane gets an unbounded box (it may cover anything).
    """
    for i, pts in enumerate(hulls_cam):
        check_shape(pts, f"hulls_cam[{i}]", (None, 3))
    boxes = np.empty((len(hulls_cam), 4))
    for i, pts in enumerate(hulls_cam):
        if np.any(pts[:, 2] <= 1e-3):
            boxes[i] = (-np.inf, -np.inf, np.inf, np.inf)
            continue
        uv = K.project(pts)
        boxes[i] = (*uv.min(axis=0), *uv.max(axis=0))
    return boxes


def count_silhouettes(renderer: Renderer, T_world_cam: np.ndarray, nodes: Sequence,
                      boxes: np.ndarray) -> SilhouetteCounts:
    """Full silhouette pixel counts of every node, in-frame and truncation-aware.

    ``boxes`` are the nodes' projected boxes (``projected_boxes``): they bound the pixels to
    look at and tell which instances reach past the image border. T_world_cam : (4, 4).
    boxes : (N, 4), N = len(nodes).
    """
    check_shape(T_world_cam, "T_world_cam", (4, 4))
    check_shape(boxes, "boxes", (len(nodes), 4))
    K = renderer.intrinsics
    W, H = K.width, K.height
    n = len(nodes)
    full = np.zeros(n, np.int64)
    trunc = np.zeros(n, np.int64)
    bbox = np.tile(np.array(EMPTY_BOX, np.int32), (n, 1))
    # pixel boxes on the 3x canvas, in tile-local coordinates of the image tile
    lo = np.floor(np.clip(boxes[:, :2] - 0.5, [-W, -H], [2 * W, 2 * H])).astype(int)
    hi = np.ceil(np.clip(boxes[:, 2:] + 0.5, [-W, -H], [2 * W, 2 * H])).astype(int)
    for start in range(0, n, SILHOUETTE_BITS):
        group = list(range(start, min(start + SILHOUETTE_BITS, n)))
        tiles = {(tx, ty): [i for i in group if _reaches(lo[i], hi[i], tx, ty, W, H)]
                 for tx in (-1, 0, 1) for ty in (-1, 0, 1)}
        for (tx, ty), members in tiles.items():
            if not members:
                continue
            bits = renderer.silhouettes(T_world_cam, [nodes[i] for i in members], (tx, ty))
            for b, i in enumerate(members):
                u0, v0 = np.maximum(lo[i] - (tx * W, ty * H), 0)
                u1, v1 = np.minimum(hi[i] - (tx * W, ty * H), (W, H))
                mask = (bits[v0:v1, u0:u1] >> b) & 1
                count = int(np.count_nonzero(mask))
                trunc[i] += count
                if (tx, ty) == (0, 0):
                    full[i] = count
                    bbox[i] = mask_box(mask, (u0, v0))
    return SilhouetteCounts(full, trunc, bbox)


def _reaches(lo, hi, tx: int, ty: int, W: int, H: int) -> bool:
    """Whether the pixel box [lo, hi) overlaps tile (tx, ty) of the 3x canvas."""
    return bool(lo[0] < (tx + 1) * W and hi[0] > tx * W and lo[1] < (ty + 1) * H
                and hi[1] > ty * H)


def mask_box(mask: np.ndarray, offset: tuple[int, int] = (0, 0)) -> tuple[int, int, int, int]:
    """Tight (x, y, w, h) box of an (H, W) boolean mask's pixels (plus offset); (-1, -1, 0, 0)
    if empty."""
    check_shape(mask, "mask", (None, None))
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return EMPTY_BOX
    cols = np.flatnonzero(mask.any(axis=0))
    return (int(cols[0] + offset[0]), int(rows[0] + offset[1]),
            int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1))


def visible_counts(instance: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """visible_px (n,) and bbox_visib (n, 4) of instances 1..n in an (H, W) instance image."""
    check_shape(instance, "instance", (None, None))
    counts = np.bincount(instance.ravel(), minlength=256)[1:n + 1].astype(np.int64)
    boxes = np.tile(np.array(EMPTY_BOX, np.int32), (n, 1))
    for i in np.flatnonzero(counts):
        boxes[i] = mask_box(instance == i + 1)
    return counts, boxes
