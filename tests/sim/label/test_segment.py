"""The support plane and an object's segment, on a synthetic frame whose plane is known."""

from __future__ import annotations

import numpy as np
import pytest

from sim.core.camera import Intrinsics
from sim.label.frames import RealFrame
from sim.label.segment import Plane, object_segment, support_plane

CAMERA = Intrinsics(300.0, 300.0, 160.0, 120.0, 320, 240)


def plane_frame(normal, offset, box=None, height=0.05) -> RealFrame:
    """The z-depth of the plane n . x = d seen by CAMERA, with a box-shaped bump ``height``
    metres towards the camera over pixel box (x0, y0, x1, y1)."""
    v, u = np.mgrid[0:CAMERA.height, 0:CAMERA.width]
    ray = np.stack([(u - CAMERA.cx) / CAMERA.fx, (v - CAMERA.cy) / CAMERA.fy,
                    np.ones(u.shape)], axis=-1)
    z = offset / (ray @ np.asarray(normal))
    if box is not None:
        x0, y0, x1, y1 = box
        z[y0:y1, x0:x1] -= height
    return RealFrame("000001", np.zeros((*z.shape, 3), np.uint8), z.astype(np.float32), CAMERA)


def test_the_plane_comes_back_with_its_normal_towards_the_camera():
    normal = np.array([0.0, -0.8, -0.6])  # a table seen from above and in front
    frame = plane_frame(normal, -0.6, box=(100, 150, 160, 200))
    plane = support_plane(frame)
    assert np.degrees(np.arccos(plane.normal @ normal)) < 0.5
    assert plane.offset == pytest.approx(-0.6, abs=1e-3)
    origin_side = plane.height(np.zeros((1, 3)))[0]
    assert origin_side > 0  # the camera is on the positive side


def test_the_segment_is_the_bump_not_the_plane():
    normal = np.array([0.0, -0.8, -0.6])
    box = (100, 150, 160, 200)
    frame = plane_frame(normal, -0.6, box=box, height=0.05)
    segment = object_segment(frame, (90, 140, 170, 210), Plane(normal, -0.6), diameter=0.2)
    expected = np.zeros(frame.depth.shape, bool)
    expected[150:200, 100:160] = True
    assert (segment == expected).all()
