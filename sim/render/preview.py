"""Turntable previews of single objects (``sim-assets show``)."""

from __future__ import annotations

import cv2
import numpy as np

from sim.assets import Asset
from sim.core.camera import Intrinsics, look_at
from sim.render.renderer import Renderer, key_lights, to_render_mesh


def turntable(asset: Asset, views: int = 4, size: tuple[int, int] = (400, 300)) -> np.ndarray:
    """(H, W * views, 3) uint8: the object from ``views`` azimuths at 30 degrees elevation.

    The camera distance frames the object's diameter; each tile is labelled with its azimuth.
    """
    w, h = size
    f = 1.2 * w
    K = Intrinsics(f, f, (w - 1) / 2, (h - 1) / 2, w, h)
    distance = 1.6 * max(asset.diameter, 0.03) * f / min(w, h)
    centre = asset.mesh.bounds.mean(axis=0)
    tiles = []
    with Renderer(K) as renderer:
        renderer.add(to_render_mesh(asset.mesh), np.eye(4))
        for i in range(views):
            az = 2 * np.pi * i / views + np.pi / 4
            el = np.deg2rad(30)
            eye = distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az),
                                       np.sin(el)])
            T = look_at(centre + eye, centre)
            renderer.set_lights(key_lights(T))
            tile = renderer.rgb(T, realistic=True, background=(0.92, 0.92, 0.92))
            tile = cv2.putText(tile.copy(), f"az {np.rad2deg(az):.0f}", (8, h - 10),
                               cv2.FONT_HERSHEY_SIMPLEX, 0.45, (40, 40, 40), 1, cv2.LINE_AA)
            tiles.append(tile)
    sheet = np.concatenate(tiles, axis=1)
    return cv2.putText(sheet, f"{asset.name}  {np.round(asset.extents * 100, 1)} cm",
                       (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (20, 20, 20), 1, cv2.LINE_AA)
