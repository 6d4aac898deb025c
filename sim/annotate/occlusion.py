"""Per-instance silhouettes, pixel counts and occlusion factors (docs/design.md).

O = 1 - lambda / mu: lambda = the instance's visible pixels in the instance image, mu = its
pixels when rendered alone at the same pose and camera. Two variants:

- in-frame (the paper's): mu counts the silhouette's pixels inside the image;
- truncation-aware: mu counts the whole silhouette, on the image plane extended by one image
  size on every side (a 3x canvas, as bop_toolkit), rendered tile by tile on the same pixel grid.

An instance with mu = 0 (nothing of it in view) has O = 1. All silhouettes of a frame, border
tiles included, come from one pass (``Renderer.tiled_silhouettes``: depth test off, one bit per
(instance, tile) pair, each pair drawn with its tile's projection), or one pass per 24 pairs: an
instance is drawn on the image and on every border tile its projected convex hull reaches, and
the pass is rasterised and read back only in the union of the pairs' boxes (the projected hulls
clipped to each tile, in the tile's own pixels).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from sim.core.camera import Intrinsics
from sim.core.checks import check_shape
from sim.render.renderer import SILHOUETTE_BITS, Renderer

EMPTY_BOX = (-1, -1, 0, 0)


@dataclass
class SilhouetteCounts:
    """Per instance (N,): full_px (in-frame), full_px_trunc, bbox_full (N, 4) x, y, w, h of
    the in-frame silhouette, bbox_trunc (N, 4) of the whole one (image coordinates, may reach
    past the border); masks (with ``keep_masks``): per instance (u0, v0, (h, w) bool) the
    in-frame silhouette in the box starting at pixel (u0, v0)."""

    full_px: np.ndarray
    full_px_trunc: np.ndarray
    bbox_full: np.ndarray
    bbox_trunc: np.ndarray | None = None
    masks: list[tuple[int, int, np.ndarray]] | None = None


def occlusion_factor(visible_px: np.ndarray, full_px: np.ndarray) -> np.ndarray:
    """O = 1 - visible / full per instance: (N,) pixel counts -> (N,) float32; 1 where full
    is 0."""
    check_shape(np.asarray(visible_px), "visible_px", (None,))
    check_shape(np.asarray(full_px), "full_px", np.shape(visible_px))
    visible = np.asarray(visible_px, float)
    full = np.asarray(full_px, float)
    ratio = np.divide(visible, full, out=np.zeros_like(visible), where=full > 0)
    return (1.0 - ratio).astype(np.float32)


def projected_outlines(K: Intrinsics, hulls_cam: Sequence[np.ndarray]) -> list:
    """Per hull (camera-frame convex hull vertices, (M, 3) each): the (M', 2) float32 convex
    polygon, in pixels, that holds its projection, or None for a hull that reaches behind the
    near plane (it may cover anything)."""
    for i, pts in enumerate(hulls_cam):
        check_shape(pts, f"hulls_cam[{i}]", (None, 3))
    outlines = []
    for pts in hulls_cam:
        if np.any(pts[:, 2] <= 1e-3):
            outlines.append(None)
            continue
        outlines.append(cv2.convexHull(K.project(pts).astype(np.float32))[:, 0, :])
    return outlines


def tile_boxes(outline: np.ndarray | None, W: int, H: int) -> dict[tuple[int, int], tuple]:
    """The tiles (tx, ty) of the 3x canvas (tile (0, 0) = the W x H image) that a projected
    outline may cover, each with a pixel box (u0, v0, u1, v1), half-open, in the tile's own
    pixels, holding every pixel centre the outline covers there (with a margin of a pixel).

    The box is that of the outline clipped to the tile: tighter than the outline's box, and a
    corner tile that only the box reaches is left out. A degenerate outline (area under a
    square pixel) keeps its plain box. None (behind the near plane) reaches everything.
    """
    if outline is None:
        return {(tx, ty): (0, 0, W, H) for tx in (-1, 0, 1) for ty in (-1, 0, 1)}
    exact = cv2.contourArea(outline) >= 1.0
    (u_lo, v_lo), (u_hi, v_hi) = outline.min(axis=0).tolist(), outline.max(axis=0).tolist()
    out = {}
    for tx in (-1, 0, 1):
        x0 = tx * W - 1.0  # the tile, one pixel larger on every side
        if exact and (u_hi < x0 or u_lo > x0 + W + 2):
            continue  # apart from the tile: no intersection (area 0)
        for ty in (-1, 0, 1):
            y0 = ty * H - 1.0
            if exact and (v_hi < y0 or v_lo > y0 + H + 2):
                continue
            points = outline
            if exact:
                rect = np.array([[x0, y0], [x0 + W + 2, y0], [x0 + W + 2, y0 + H + 2],
                                 [x0, y0 + H + 2]], np.float32)
                area, clipped = cv2.intersectConvexConvex(outline, rect)
                if area <= 0.0:
                    continue
                points = clipped[:, 0, :]
            lo = np.floor(points.min(axis=0) - 0.5).astype(int) - (tx * W, ty * H)
            hi = np.ceil(points.max(axis=0) + 0.5).astype(int) - (tx * W, ty * H)
            lo, hi = np.maximum(lo, 0), np.minimum(hi, (W, H))
            if np.all(hi > lo):
                out[tx, ty] = (int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1]))
    return out


def count_silhouettes(renderer: Renderer, T_world_cam: np.ndarray, nodes: Sequence,
                      hulls_cam: Sequence[np.ndarray], keep_masks: bool = False
                      ) -> SilhouetteCounts:
    """Full silhouette pixel counts of every node, in-frame and truncation-aware.

    ``hulls_cam`` are the nodes' convex hull vertices in the camera frame, (M, 3) each: their
    projections bound the pixels to look at and tell which instances reach past the image
    border. T_world_cam : (4, 4).
    """
    check_shape(T_world_cam, "T_world_cam", (4, 4))
    if len(hulls_cam) != len(nodes):
        raise ValueError(f"hulls_cam: expected one hull per node ({len(nodes)}), "
                         f"got {len(hulls_cam)}")
    K = renderer.intrinsics
    W, H = K.width, K.height
    n = len(nodes)
    full = np.zeros(n, np.int64)
    trunc = np.zeros(n, np.int64)
    bbox = np.tile(np.array(EMPTY_BOX, np.int32), (n, 1))
    boxes = [tile_boxes(o, W, H) for o in projected_outlines(K, hulls_cam)]
    bbox_trunc = bbox.copy()
    masks = [(0, 0, np.zeros((0, 0), bool))] * n if keep_masks else None
    # every (instance, tile) pair its own bit, SILHOUETTE_BITS pairs a pass, rasterised only
    # in the union of the pairs' boxes (every tile maps onto the same W x H pixels)
    pairs = [(i, tile, box) for i in range(n) for tile, box in boxes[i].items()]
    for start in range(0, len(pairs), SILHOUETTE_BITS):
        chunk = pairs[start:start + SILHOUETTE_BITS]
        pair_boxes = np.array([box for _, _, box in chunk])
        x0, y0 = pair_boxes[:, :2].min(axis=0)
        x1, y1 = pair_boxes[:, 2:].max(axis=0)
        bits = renderer.tiled_silhouettes(T_world_cam, [(nodes[i], tile) for i, tile, _ in chunk],
                                          box=(int(x0), int(y0), int(x1 - x0), int(y1 - y0)))
        for b, ((i, tile, _), (u0, v0, u1, v1)) in enumerate(zip(chunk, pair_boxes.tolist())):
            mask = (bits[v0 - y0:v1 - y0, u0 - x0:u1 - x0] & (1 << b)) != 0
            count = int(np.count_nonzero(mask))
            trunc[i] += count
            if count:
                x, y, w, h = mask_box(mask)
                bbox_trunc[i] = _union2(bbox_trunc[i], (x + u0 + tile[0] * W,
                                                        y + v0 + tile[1] * H, w, h))
                if tile == (0, 0):
                    bbox[i] = (x + u0, y + v0, w, h)
            if tile == (0, 0):
                full[i] = count
                if keep_masks:
                    masks[i] = (int(u0), int(v0), mask.astype(bool))
    return SilhouetteCounts(full, trunc, bbox, bbox_trunc, masks)


def _union2(a, b: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    """``union_box([a, b])`` for a box ``a`` (maybe empty) and a box ``b`` that is not."""
    ax, ay, aw, ah = (int(v) for v in a)
    if aw <= 0:
        return b
    bx, by, bw, bh = b
    x0, y0 = min(ax, bx), min(ay, by)
    return x0, y0, max(ax + aw, bx + bw) - x0, max(ay + ah, by + bh) - y0


def union_box(boxes: np.ndarray | Sequence[tuple[int, int, int, int]]
              ) -> tuple[int, int, int, int]:
    """The (x, y, w, h) box around (N, 4) (x, y, w, h) boxes; empty boxes (w = 0) add
    nothing, and none but empty ones give EMPTY_BOX."""
    boxes = np.asarray(boxes).reshape(-1, 4)
    boxes = boxes[boxes[:, 2] > 0]
    if len(boxes) == 0:
        return EMPTY_BOX
    x0, y0 = boxes[:, :2].min(axis=0)
    x1, y1 = (boxes[:, :2] + boxes[:, 2:]).max(axis=0)
    return int(x0), int(y0), int(x1 - x0), int(y1 - y0)


def mask_box(mask: np.ndarray, offset: tuple[int, int] = (0, 0)) -> tuple[int, int, int, int]:
    """Tight (x, y, w, h) box of an (H, W) boolean mask's pixels (plus offset); (-1, -1, 0, 0)
    if empty."""
    check_shape(mask, "mask", (None, None))
    if mask.dtype == bool and mask.size and mask.flags.c_contiguous:
        # OpenCV's box of a uint8 image's non-zero pixels: the same box, a fraction of the cost
        x, y, w, h = cv2.boundingRect(mask.view(np.uint8))
        if w == 0:
            return EMPTY_BOX
        return int(x + offset[0]), int(y + offset[1]), int(w), int(h)
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return EMPTY_BOX
    cols = np.flatnonzero(mask.any(axis=0))
    return (int(cols[0] + offset[0]), int(rows[0] + offset[1]),
            int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1))


def visible_counts(instance: np.ndarray, n: int, within: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """visible_px (n,) and bbox_visib (n, 4) of instances 1..n in an (H, W) instance image.

    ``within`` (n, 4) x, y, w, h: boxes that should hold each instance's pixels (its full
    silhouette's): a box is searched instead of the image where it holds all of them (its
    count is checked), else the image; the result is the same either way.
    """
    check_shape(instance, "instance", (None, None))
    if instance.dtype == np.uint8 and instance.size < 1 << 24:  # exact float32 counts
        image = np.ascontiguousarray(instance)
        counts = cv2.calcHist([image], [0], None, [256], [0, 256]).ravel()[1:n + 1]
        counts = counts.astype(np.int64)
    else:
        image = instance
        counts = np.bincount(instance.ravel(), minlength=256)[1:n + 1].astype(np.int64)
    boxes = np.tile(np.array(EMPTY_BOX, np.int32), (n, 1))
    for i in np.flatnonzero(counts):
        if within is not None and within[i][2] > 0:
            x, y, w, h = (int(v) for v in within[i])
            crop = image[y:y + h, x:x + w] == i + 1
            if np.count_nonzero(crop) == counts[i]:
                boxes[i] = mask_box(crop, (x, y))
                continue
        boxes[i] = mask_box(image == i + 1)
    return counts, boxes
