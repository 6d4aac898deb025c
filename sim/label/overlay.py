"""A picture of a fit: the real colour image, the visible mask tinted and the rendered model's
outline drawn, with the object's name and its depth residual."""

from __future__ import annotations

import cv2
import numpy as np

TINT = np.array([0, 200, 0], np.float32)  # RGB of the visible mask's tint
OUTLINE = (255, 0, 255)  # RGB of the full silhouette's outline


def fit_overlay(rgb: np.ndarray, full_mask: np.ndarray, visible_mask: np.ndarray,
                label: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB: ``rgb`` with ``visible_mask`` tinted, the outline of ``full_mask``
    (both (H, W) bool) and ``label`` at the outline's top-left."""
    image = rgb.astype(np.float32)
    image[visible_mask] = 0.55 * image[visible_mask] + 0.45 * TINT
    image = image.astype(np.uint8)
    contours, _ = cv2.findContours(full_mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(image, contours, -1, OUTLINE, 1)
    if full_mask.any():
        v, u = np.nonzero(full_mask)
        cv2.putText(image, label, (int(u.min()), max(int(v.min()) - 4, 12)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, OUTLINE, 1, cv2.LINE_AA)
    return image
