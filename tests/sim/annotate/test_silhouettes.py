"""Objects rendered alone (sim/annotate/silhouettes.py): the full silhouette of an object is
its visible pixels when nothing is in front of it; models come from the dict or the loader."""

import cv2
import numpy as np
import pytest

from sim.annotate.occlusion import tile_boxes
from sim.annotate.silhouettes import Silhouettes
from sim.core.camera import Intrinsics
from sim.core.errors import ExportError
from sim.render.renderer import Renderer, to_render_mesh
from tests.helpers import box_asset, translation


def test_full_silhouette_equals_the_visible_pixels_of_an_object_alone():
    K = Intrinsics.ycbv()
    box = box_asset((0.08, 0.05, 0.04), class_id=40)
    poses = np.stack([translation(0.02, -0.01, 0.6), translation(-0.2, 0.0, 0.7)])
    loaded = []
    sil = Silhouettes({40: box}, load=lambda i: loaded.append(i) or box_asset(
        (0.05, 0.05, 0.05), class_id=i))
    try:
        counts = sil.counts(K, [40, 41], poses)
        again = sil.counts(K, [41], poses[1:])
    finally:
        sil.close()
    assert loaded == [41]  # loaded once, on first use
    with Renderer(K) as renderer:
        node = renderer.add(to_render_mesh(box.mesh), poses[0])
        instance, _ = renderer.instances(np.eye(4), [node], [])
    assert counts.full_px[0] == np.count_nonzero(instance == 1) > 1000
    assert counts.full_px_trunc[0] == counts.full_px[0]  # inside the image
    assert counts.full_px_trunc[1] > counts.full_px[1]  # cut by the left border
    assert again.full_px[0] == counts.full_px[1]
    _, _, mask = counts.masks[0]
    assert mask.sum() == counts.full_px[0]


def test_a_missing_model_is_an_export_error():
    sil = Silhouettes({})
    with pytest.raises(ExportError, match="object 7: no model for it"):
        sil.asset(7)


def test_tile_boxes_skip_only_tiles_apart_from_the_outline():
    """Tiles whose box the outline's box does not reach are left out before clipping: the
    boxes are those of clipping the outline to every tile."""
    W, H = 640, 480

    def clipped_everywhere(outline):
        out = {}
        for tx in (-1, 0, 1):
            for ty in (-1, 0, 1):
                x0, y0 = tx * W - 1.0, ty * H - 1.0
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

    rng = np.random.default_rng(0)
    for _ in range(300):
        centre = rng.uniform([-400, -300], [1040, 780])
        points = (centre + rng.normal(scale=rng.uniform(5, 300), size=(12, 2))).astype(np.float32)
        outline = cv2.convexHull(points)[:, 0, :]
        if cv2.contourArea(outline) >= 1.0:
            assert tile_boxes(outline, W, H) == clipped_everywhere(outline)
