"""Amodal masks: each instance's full in-frame silhouette (rendered alone, occluders ignored),
stored run-length encoded as COCO's uncompressed RLE.

COCO's RLE of an (H, W) mask: the lengths of alternating runs of 0 and 1 over the pixels in
column-major order (down the first column, then the next), starting with a run of 0 (of length
0 when the first pixel is set). pycocotools reads it as ``{"size": [H, W], "counts": counts}``
(``mask.frPyObjects``). The counts sum to H * W.
"""

from __future__ import annotations

import numpy as np


def encode_rle(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool -> (R,) uint32 COCO run lengths (column-major, first run of zeros)."""
    flat = np.asarray(mask, bool).T.ravel()
    change = np.flatnonzero(flat[1:] != flat[:-1]) + 1
    bounds = np.concatenate([[0], change, [flat.size]])
    counts = np.diff(bounds)
    if flat.size and flat[0]:
        counts = np.concatenate([[0], counts])
    return counts.astype(np.uint32)


def decode_rle(counts: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(R,) COCO run lengths -> (H, W) bool mask."""
    h, w = shape
    values = np.arange(len(counts)) % 2 == 1
    flat = np.repeat(values, np.asarray(counts, np.int64))
    if flat.size != h * w:
        raise ValueError(f"run lengths sum to {flat.size}, expected {h} x {w} = {h * w}")
    return flat.reshape(w, h).T


def paste_crop(u0: int, v0: int, crop: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The (H, W) bool mask that is ``crop`` at pixel (u0, v0) and empty elsewhere."""
    mask = np.zeros(shape, bool)
    h, w = crop.shape
    mask[v0:v0 + h, u0:u0 + w] = crop
    return mask


def crop_to_rle(u0: int, v0: int, crop: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """RLE of the (H, W) mask that is ``crop`` at pixel (u0, v0) and empty elsewhere."""
    return encode_rle(paste_crop(u0, v0, crop, shape))
